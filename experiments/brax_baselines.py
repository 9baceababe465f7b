"""brax's SAC and PPO as baselines (`algo=brax_sac`, `algo=brax_ppo`), run with brax's own
`train` functions on `envs.to_brax(task)` and evaluated with this project's protocol.

`brax.*` in the config are the train function's keyword arguments (experiments/configs/algo/
brax_*.yaml says where each value comes from). The runner sets the rest:
- num_timesteps = steps (rounded up to whole eval blocks), num_evals = blocks + 1;
- evaluation: `eval_episodes` noise-free (deterministic_eval) episodes per eval goal on the
  task's eval env, the goals dealt round robin (envs.brax_wrap), success at the final step,
  as for HIRO and TD3;
- episode_length = the task's, seed = `seed` + i for seed i (brax trains one seed per call, so
  seeds run one after another, not vmapped);
- brax's own checkpoints go to OUT/checkpoints/seed_<i>/.
The rows of metrics.csv, summary.json and the plots are the other algorithms', so compare.py
overlays them; the loss columns are brax's `training/*` metrics.
"""

from __future__ import annotations

import inspect
import os
import time

from hirl_jax import run_folder

ALGOS = ("brax_sac", "brax_ppo")
# Set by the runner, so not settable through `brax.*`.
RUNNER_SET = ("environment", "num_timesteps", "episode_length", "num_evals", "seed", "eval_env",
              "num_eval_envs", "wrap_env", "wrap_env_fn", "progress_fn", "policy_params_fn",
              "deterministic_eval", "checkpoint_logdir", "save_checkpoint_path",
              "restore_checkpoint_path", "restore_params", "randomization_fn")


def train_fn(algo: str):
  import envs.brax_bridge  # noqa: F401  (jax compatibility for brax, before its trainers run)
  if algo == "brax_sac":
    from brax.training.agents.sac import train as sac
    return sac.train
  from brax.training.agents.ppo import train as ppo
  return ppo.train


def check(cfg, blocks: int) -> dict:
  """The `brax.*` keyword arguments, checked against the train function's signature and
  brax's own constraints; ValueError naming the key, the value and what is allowed."""
  from omegaconf import OmegaConf
  kw = OmegaConf.to_container(cfg.brax) if "brax" in cfg else {}
  params = inspect.signature(train_fn(cfg.algo)).parameters
  allowed = sorted(k for k in params if k not in RUNNER_SET)
  for k, v in kw.items():
    if k in RUNNER_SET:
      raise ValueError(f"brax.{k}={v!r}: set by the runner (from steps, eval_every, "
                       f"eval_episodes, seed or the env); not a brax.* key")
    if k not in params:
      raise ValueError(f"brax.{k}: not an argument of {cfg.algo}'s train; allowed: "
                       f"{', '.join(allowed)}")
  steps = blocks * cfg.eval_every
  n_envs = kw.get("num_envs", 1)
  if cfg.algo == "brax_sac" and kw.get("min_replay_size", 0) >= steps:
    raise ValueError(f"brax.min_replay_size={kw['min_replay_size']}: must be below "
                     f"steps={steps}")
  if cfg.algo == "brax_ppo":
    b, m = kw.get("batch_size", 32), kw.get("num_minibatches", 16)
    if (b * m) % n_envs:
      raise ValueError(f"brax.batch_size={b} x brax.num_minibatches={m} must be a multiple of "
                       f"brax.num_envs={n_envs} (brax's PPO)")
  return kw


def run(cfg, blocks: int, out: str, t_start: float, on_rows) -> list[dict]:
  """Trains cfg.seeds seeds one after another, each on its own `seconds` clock; calls
  on_rows(rows, seeds_done) after every evaluation (rows: all so far) and returns the rows."""
  import numpy as np
  from omegaconf import OmegaConf

  import envs
  from hirl_jax.run_folder import env_overrides_of
  from hirl_jax.runtime import cpu_times, steal_share

  overrides = env_overrides_of({"env": cfg.env, "env_defaults": cfg.env_defaults,
                                "env_overrides": OmegaConf.to_container(cfg.env_overrides)})
  env = envs.to_brax(envs.make(cfg.env, **overrides))
  eval_env = envs.to_brax(envs.make(cfg.env, **{**overrides, "mode": "eval"}))
  names = list(eval_env.env.eval_goal_names)
  n_goals = len(names)
  kw = check(cfg, blocks)
  train = train_fn(cfg.algo)
  rows: list[dict] = []
  for s in range(cfg.seeds):
    # each seed's `seconds` counts from its own start (seed 0's from the run's, compile
    # included), as a seed process's under workers > 1, not from the seeds before it
    seed_start = t_start if s == 0 else time.perf_counter()
    cpu = [cpu_times()]  # each row's `steal`: the share stolen since the seed's last row

    def progress(step, metrics, s=s, seed_start=seed_start, cpu=cpu):
      if step == 0:  # brax's evaluation before training; the other algorithms have none
        return
      now = cpu_times()
      steal, cpu[0] = steal_share(cpu[0], now), now
      m = {k: float(np.asarray(v)) for k, v in metrics.items()}
      losses = {k.split("/", 1)[1]: v for k, v in m.items() if k.startswith("training/")
                and not k.endswith(("sps", "walltime"))}
      seconds = round(time.perf_counter() - seed_start, 2)
      for gi, g in enumerate(names):
        # goal gi is in 1 of every n_goals eval envs, so the mean over envs times n_goals is
        # the mean over that goal's episodes
        rows.append({"step": int(step), "seconds": seconds,
                     "steal": None if steal is None else round(steal, 4), "seed": s, "goal": g,
                     **{c: n_goals * m[f"eval/episode_{c}_{gi}"]
                        for c in ("success", "any_success", "return", "final_distance")},
                     **losses})
      on_rows(rows, s)

    kwargs = dict(environment=env, num_timesteps=blocks * cfg.eval_every,
                  episode_length=env.episode_length, num_evals=blocks + 1, seed=cfg.seed + s,
                  eval_env=eval_env, num_eval_envs=n_goals * cfg.eval_episodes,
                  wrap_env_fn=envs.brax_wrap, deterministic_eval=True, progress_fn=progress,
                  **kw)
    ckpt = os.path.abspath(run_folder.brax_seed_checkpoints(out, s))
    kwargs["checkpoint_logdir" if cfg.algo == "brax_sac" else "save_checkpoint_path"] = ckpt
    train(**kwargs)
    on_rows(rows, s + 1)
  return rows
