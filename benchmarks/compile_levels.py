"""Compile time against run time of one whole training program at XLA's CPU optimisation levels.

    python benchmarks/compile_levels.py [--set key=value ...] [--seeds 2] [--goal 16,0]
        [--levels 3,2,1,0]

The CI-sized learning tests compile a whole `train` program once and run it once: their cost is
compile plus run. XLA's defaults (LLVM at -O3 here) make the fastest code and the slowest
compile; `hirl_jax.train.QUICK_COMPILE` (level 0, no fusion emitters) halves the running (docs/
ci-profile.md). This prints, for each level, the seconds to compile and to run the
runner's program (`run.compose` of `--set`, `--seeds` seeds vmapped from split(PRNGKey(0)), as
tests/test_hac.py and tests/test_point_layouts.py do), their sum, the sum's ratio to the first
level's measured in the same process, and the success at `--goal` (seeds x evaluations), since
other compiled code rounds differently and a learning test's outcome may move with it. Each
level's program is compiled fresh (the persistent compilation cache is off here).
"""

from __future__ import annotations

import argparse
import os
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def options(level: int) -> dict:
  if level == 0:
    from hirl_jax.train import QUICK_COMPILE
    return dict(QUICK_COMPILE)
  return {"xla_backend_optimization_level": level}


def main(argv=None):
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--set", nargs="*", default=["env=pointmaze", "algo=hiro", "schedule=fast",
                                              "steps=24000", "eval_every=4000",
                                              "eval_episodes=10"],
                 help="runner overrides (default: tests/test_schedules.py's run)")
  p.add_argument("--seeds", type=int, default=1)
  p.add_argument("--goal", default="16,16")
  p.add_argument("--levels", default="3,2,1,0",
                 help="comma list; 0 means hirl_jax.train.QUICK_COMPILE (level 0, no fusion "
                      "emitters)")
  a = p.parse_args(argv)
  levels = a.levels.split(",")
  bad = [x for x in levels if x not in ("0", "1", "2", "3")]
  if bad:
    p.error(f"--levels: {bad} not allowed; allowed: 0, 1, 2, 3")
  levels = [int(x) for x in levels]

  import jax
  import numpy as np
  from experiments import run
  jax.config.update("jax_enable_compilation_cache", False)  # every level compiles
  env, trainer, hyper, _ = run.build(run.compose(a.set))
  if a.goal not in env.eval_goal_names:
    p.error(f"--goal {a.goal!r}: allowed for this env: {', '.join(env.eval_goal_names)}")
  g = env.eval_goal_names.index(a.goal)
  keys = jax.random.split(jax.random.PRNGKey(0), a.seeds)
  fn = jax.vmap(trainer.train, in_axes=(0, None))
  lowered = jax.jit(fn).lower(keys, hyper)
  print(f"{' '.join(a.set)}, {a.seeds} seed(s), {jax.devices()[0].device_kind}")
  print(f"{'level':>5s} {'compile s':>9s} {'run s':>7s} {'sum s':>7s} {'ratio':>6s}  "
        f"success at {a.goal} (seeds x evaluations)")
  first = None
  for lv in levels:
    t0 = time.perf_counter()
    compiled = lowered.compile(compiler_options=options(lv))
    t1 = time.perf_counter()
    _, m = compiled(keys, hyper)
    succ = np.asarray(jax.block_until_ready(m["success"]))[:, :, g]
    t2 = time.perf_counter()
    total = t2 - t0
    first = first or total
    rows = " | ".join(" ".join(f"{x:.1f}" for x in s) for s in succ)
    print(f"{lv:5d} {t1 - t0:9.1f} {t2 - t1:7.1f} {total:7.1f} {total / first:6.2f}  {rows}",
          flush=True)


if __name__ == "__main__":
  main()
