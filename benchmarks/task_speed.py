"""The ant tasks' training speed under `schedule=fast`, evaluations included: Maze, Push and Fall
side by side, each case alone in a fresh process, the rounds alternating between the cases.

    python benchmarks/task_speed.py [--cases antmaze,antpush,antfall] [--rounds 3]
        [--iters 100] [--windows 2] [--algo hiro] [--set KEY=VALUE ...]

A case is `TASK` or `TASK:BACKEND` (`antpush:mujoco_c`: the physics stepped by MuJoCo C,
envs/mujoco_c.py). Each is experiments/run.py's own config (`env=TASK algo=ALGO schedule=fast`,
plus `+env_overrides.backend=BACKEND` and the `--set` overrides), built as the runner builds it,
one seed. In its process the case compiles `iters` training iterations in one jitted scan and
the trainer's evaluation (`eval_episodes` noise-free episodes per eval goal), both vmapped over
the one seed as the runner's block is. The first call of the iterations runs through the
warm-up, so the timed calls are all past it; each program is then timed `windows` times (the
fastest counts). A run's block is `iters_per_block` iterations and one evaluation, so

    env steps/s = eval_every / (iters_per_block * t_iteration + t_evaluation)

the rate the run's `seconds` column gives per block, less its checkpoint and CSV writes.
Prints every round's figures, then per case the medians and the median per-round ratio to
the first case, which was measured in the same rounds.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BACKENDS = ("mjx", "mujoco_c")


def parse_case(case: str) -> tuple[str, str]:
  """'antpush:mujoco_c' -> ('antpush', 'mujoco_c'); a bare task is on MJX."""
  task, _, backend = case.partition(":")
  backend = backend or "mjx"
  if backend not in BACKENDS:
    raise SystemExit(f"--cases {case!r}: backend {backend!r}; allowed: {', '.join(BACKENDS)}")
  return task, backend


def overrides(task: str, backend: str, algo: str, sets: list[str]) -> list[str]:
  """The runner's command-line overrides for a case."""
  out = [f"env={task}", f"algo={algo}", "schedule=fast", "seeds=1"]
  if backend != "mjx":
    out.append(f"+env_overrides.backend={backend}")
  return out + list(sets)


def block_rate(eval_every: int, iters_per_block: int, t_iteration: float,
               t_evaluation: float) -> float:
  """Env steps/s of a block: `iters_per_block` iterations of `t_iteration` s, one evaluation."""
  return eval_every / (iters_per_block * t_iteration + t_evaluation)


def measure(argv: list[str], iters: int, windows: int) -> dict:
  """One case in this process: seconds per iteration and per evaluation, and the block rate."""
  from experiments import run
  import jax
  import jax.numpy as jnp
  from hirl_jax.train import vmap_seeds

  cfg = run.compose(argv)
  run.apply_tune_malloc(cfg)
  run.use_compilation_cache()  # later rounds load the programs the first one compiled
  env, trainer, hyper, _ = run.build(cfg)
  keys = run.seed_keys(cfg)
  state = jax.jit(vmap_seeds(trainer.init))(keys, hyper)
  iterate = jax.jit(lambda st, first: jax.lax.scan(
      vmap_seeds(trainer.iteration, (0, None)), st, first + jnp.arange(iters))[0],
      donate_argnums=0)
  evaluate = jax.jit(vmap_seeds(trainer.evaluate, (0, None)))
  warmup_iters = -(-trainer.cfg.warmup_steps // trainer.cfg.steps_per_iter)
  first = 0
  t0 = time.perf_counter()
  while first < max(warmup_iters, 1):  # compile, then run through the warm-up
    state = iterate(state, jnp.int32(first))
    first += iters
  jax.block_until_ready(evaluate(state, jax.random.PRNGKey(0)))
  compile_s = time.perf_counter() - t0
  t_iter = []
  for _ in range(windows):
    t = time.perf_counter()
    state = jax.block_until_ready(iterate(state, jnp.int32(first)))
    t_iter.append((time.perf_counter() - t) / iters)
    first += iters
  t_eval = []
  for w in range(windows):
    t = time.perf_counter()
    jax.block_until_ready(evaluate(state, jax.random.PRNGKey(1 + w)))
    t_eval.append(time.perf_counter() - t)
  tc = trainer.cfg
  return dict(t_iteration=min(t_iter), t_evaluation=min(t_eval), compile_s=compile_s,
              steps_per_iter=tc.steps_per_iter, iters_per_block=trainer.iters_per_block,
              eval_every=tc.eval_every, eval_goals=int(env.eval_goals.shape[0]),
              eval_episodes=tc.eval_episodes, episode_length=env.config.episode_length,
              sps=block_rate(tc.eval_every, trainer.iters_per_block, min(t_iter), min(t_eval)),
              train_sps=tc.steps_per_iter / min(t_iter))


def one_case(argv: list[str], iters: int, windows: int) -> dict:
  """`measure` in a fresh process (this script's `--case`)."""
  cmd = [sys.executable, os.path.abspath(__file__), "--case", json.dumps(argv),
         "--iters", str(iters), "--windows", str(windows)]
  out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
  if out.returncode:
    raise RuntimeError(f"case {argv} failed:\n{out.stderr[-3000:]}")
  return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> dict:
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--cases", default="antmaze,antpush,antfall")
  p.add_argument("--rounds", type=int, default=3)
  p.add_argument("--iters", type=int, default=100, help="iterations per timed call")
  p.add_argument("--windows", type=int, default=2, help="timed calls per program")
  p.add_argument("--algo", default="hiro")
  p.add_argument("--set", action="append", default=[], help="a runner override, all cases")
  p.add_argument("--case", help=argparse.SUPPRESS)  # internal: one case's overrides as JSON
  a = p.parse_args(argv)
  if a.case:
    print(json.dumps(measure(json.loads(a.case), a.iters, a.windows)))
    return {}
  cases = {c: overrides(*parse_case(c), a.algo, a.set) for c in a.cases.split(",")}
  runs = {c: [] for c in cases}
  print(f"{'round':>5} {'case':24s} {'env steps/s':>11s} {'training':>9s} {'ms/iter':>8s} "
        f"{'eval s':>7s}  (compile s)")
  for r in range(a.rounds):
    for c, args in cases.items():
      x = one_case(args, a.iters, a.windows)
      runs[c].append(x)
      print(f"{r + 1:>5} {c:24s} {x['sps']:11.1f} {x['train_sps']:9.1f} "
            f"{1e3 * x['t_iteration']:8.2f} {x['t_evaluation']:7.2f}  ({x['compile_s']:.0f})",
            flush=True)
  first = next(iter(cases))
  x0 = runs[first][0]
  print(f"\n{a.algo}, schedule=fast, 1 seed, median of {a.rounds} alternating rounds; a block is "
        f"{x0['iters_per_block']} iterations of {x0['steps_per_iter']} env steps and one "
        f"evaluation")
  print(f"{'case':24s} {'env steps/s':>11s} {'x ' + first:>14s} {'training':>9s} "
        f"{'eval s':>7s} {'eval share':>10s} {'eval episodes':>13s}")
  summary = {}
  for c, xs in runs.items():
    ratio = statistics.median(x["sps"] / b["sps"] for x, b in zip(xs, runs[first]))
    sps = statistics.median(x["sps"] for x in xs)
    t_eval = statistics.median(x["t_evaluation"] for x in xs)
    share = statistics.median(x["t_evaluation"] * x["sps"] / x["eval_every"] for x in xs)
    eps = f"{xs[0]['eval_goals']} x {xs[0]['eval_episodes']} x {xs[0]['episode_length']}"
    print(f"{c:24s} {sps:11.1f} {ratio:14.2f} {statistics.median(x['train_sps'] for x in xs):9.1f} "
          f"{t_eval:7.2f} {share:10.1%} {eps:>13s}")
    summary[c] = dict(sps=sps, ratio=ratio, rounds=xs)
  return summary


if __name__ == "__main__":
  main()
