"""Runs an experiment: every seed vmapped in one jitted program, evaluated every `eval_every`.

    python experiments/run.py env=pointmaze algo=hiro seeds=2 steps=150000 out=DIR
    python experiments/run.py env=antmaze seeds=10 train.num_envs=4 hyper.lo.critic_lr=3e-4

Overrides are Hydra's key=value: `env=` and `algo=` pick experiments/configs/{env,algo}/*.yaml,
any other key is a path in experiments/configs/config.yaml. The run goes block by block (one
block = `eval_every` env steps per seed, then an evaluation) through one compiled program, and
rewrites these after every block, so a stopped run keeps what it had:

  DIR/config.yaml    the resolved config
  DIR/metrics.csv    one row per (step, seed, eval goal): success, any-step success, return,
                     final distance, and the block's mean training losses
  DIR/summary.json   {"final_success": {goal: [per seed]}, "best_success": {goal: [per seed]}}
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

CONFIG_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "configs")


class UsageError(Exception):
  """Bad input: reported as one line, exit code 2, before anything is compiled."""


def compose(overrides: list[str]):
  """The resolved OmegaConf config for `overrides` (UsageError on anything Hydra rejects)."""
  from hydra import compose as hydra_compose, initialize_config_dir
  from hydra.errors import HydraException
  from omegaconf import OmegaConf
  from omegaconf.errors import OmegaConfBaseException

  for o in overrides:
    if "=" not in o:
      raise UsageError(f"argument {o!r} is not key=value")
  try:
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base=None):
      cfg = hydra_compose("config", overrides=overrides)
    OmegaConf.resolve(cfg)
  except (HydraException, OmegaConfBaseException) as e:
    raise UsageError(str(e).strip().splitlines()[0]) from None
  return cfg


def build(cfg):
  """(env, Trainer, Hyper, n_blocks) from a composed config; UsageError on bad values."""
  from omegaconf import OmegaConf

  import envs
  from hirl_jax.agent import TD3Hyper
  from hirl_jax.train import Hyper, TrainConfig, make_train

  def positive_int(key):
    v = cfg[key]
    if not isinstance(v, int) or isinstance(v, bool) or v <= 0:
      raise UsageError(f"{key}={v!r}: must be a positive integer")
    return v

  for key in ("seeds", "steps", "eval_every", "eval_episodes"):
    positive_int(key)
  train_kw = OmegaConf.to_container(cfg.train)
  for k in ("hidden_lo", "hidden_hi"):
    train_kw[k] = tuple(train_kw[k])
  try:
    env = envs.make(cfg.env, **OmegaConf.to_container(cfg.env_overrides))
    tc = TrainConfig(algo=cfg.algo, total_steps=cfg.steps, eval_every=cfg.eval_every,
                     eval_episodes=cfg.eval_episodes, **train_kw)
    # Round the budget up to whole evaluation blocks.
    blocks = -(-cfg.steps // cfg.eval_every)
    tc = dataclasses.replace(tc, total_steps=blocks * cfg.eval_every)
    trainer = make_train(env, tc)
    hyper_kw = OmegaConf.to_container(cfg.hyper)
    hyper = Hyper(lo=TD3Hyper(**hyper_kw.pop("lo")), hi=TD3Hyper(**hyper_kw.pop("hi")),
                  **hyper_kw)
  except (ValueError, TypeError) as e:
    raise UsageError(str(e)) from None
  return env, trainer, hyper, blocks


def _write_csv(path, rows):
  tmp = path + ".tmp"
  with open(tmp, "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
  os.replace(tmp, path)


def _write_json(path, obj):
  tmp = path + ".tmp"
  with open(tmp, "w") as f:
    json.dump(obj, f, indent=2)
  os.replace(tmp, path)


def summarize(rows, goal_names, seeds):
  """final_success and best_success per eval goal, lists over seeds."""
  final = {g: [0.0] * seeds for g in goal_names}
  best = {g: [0.0] * seeds for g in goal_names}
  last_step = max(r["step"] for r in rows)
  for r in rows:
    g, s = r["goal"], r["seed"]
    best[g][s] = max(best[g][s], r["success"])
    if r["step"] == last_step:
      final[g][s] = r["success"]
  return {"final_success": final, "best_success": best, "step": last_step}


def main(argv: list[str]) -> int:
  try:
    cfg = compose(argv)
    env, trainer, hyper, blocks = build(cfg)
  except UsageError as e:
    print(f"run.py: {e}", file=sys.stderr)
    return 2
  import jax
  import numpy as np
  from omegaconf import OmegaConf
  from tqdm import tqdm

  out = cfg.out or os.path.join("runs", f"{cfg.env}-{cfg.algo}")
  os.makedirs(out, exist_ok=True)
  with open(os.path.join(out, "config.yaml"), "w") as f:
    f.write(OmegaConf.to_yaml(cfg))

  seeds = cfg.seeds
  keys = jax.random.split(jax.random.PRNGKey(cfg.seed), seeds)
  init = jax.jit(jax.vmap(trainer.init, in_axes=(0, None)))
  block = jax.jit(jax.vmap(trainer.block, in_axes=(0, None)), donate_argnums=0)
  state = init(keys, hyper)
  names = list(env.eval_goal_names)
  rows = []
  bar = tqdm(total=blocks * cfg.eval_every, unit="step", desc=f"{cfg.env}/{cfg.algo}",
             dynamic_ncols=True)
  t_start = time.perf_counter()
  for b in range(blocks):
    state, m = block(state, np.int32(b))
    m = jax.device_get(m)
    step = int(m["steps"][0])
    losses = {k: m[k] for k in m if k.endswith(("_critic", "_actor"))}
    for s in range(seeds):
      for gi, g in enumerate(names):
        rows.append({"step": step, "seed": s, "goal": g,
                     "success": float(m["success"][s, gi]),
                     "any_success": float(m["any_success"][s, gi]),
                     "return": float(m["return"][s, gi]),
                     "final_distance": float(m["final_distance"][s, gi]),
                     **{k: float(v[s]) for k, v in losses.items()}})
    _write_csv(os.path.join(out, "metrics.csv"), rows)
    _write_json(os.path.join(out, "summary.json"), summarize(rows, names, seeds))
    bar.update(cfg.eval_every)
    rate = step * seeds / (time.perf_counter() - t_start)
    bar.set_postfix({"env steps/s": f"{rate:.0f}",
                     **{g: f"{np.mean(m['success'][:, gi]):.2f}" for gi, g in enumerate(names)}})
  bar.close()
  summary = summarize(rows, names, seeds)
  for g in names:
    print(f"{g}: final success {summary['final_success'][g]}, best {summary['best_success'][g]}")
  print(f"results in {os.path.abspath(out)}/ (config.yaml, metrics.csv, summary.json)")
  return 0


if __name__ == "__main__":
  sys.exit(main(sys.argv[1:]))
