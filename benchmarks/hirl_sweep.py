"""A HiRL hyperparameter sweep as one vmapped program (the evidence in docs/hirl-defaults.md).

    python benchmarks/hirl_sweep.py [--grid alpha_pi=0,0.5,1] [--grid beta_start=0.2,0.5]
        [--seeds 2] [overrides for experiments/run.py, e.g. steps=60000]

Every grid point x seed is one lane of `jax.vmap(train)`; prints mean final and best success
per eval goal for each point.
"""

import argparse
import dataclasses
import itertools


import jax  # noqa: E402
import numpy as np  # noqa: E402

from hirl_jax.train import stack_hypers  # noqa: E402
from experiments.run import build, compose  # noqa: E402


def main():
  p = argparse.ArgumentParser()
  p.add_argument("--grid", action="append", default=[], help="Hyper field=v1,v2,...")
  p.add_argument("--seeds", type=int, default=2)
  a, rest = p.parse_known_args()
  grid = [(k, [float(x) for x in v.split(",")]) for k, v in (g.split("=") for g in a.grid)]
  grid = grid or [("alpha_pi", [0.0, 0.5, 1.0])]
  cfg = compose(["env=pointmaze", "algo=hirl", "steps=60000"] + rest)
  env, trainer, base, _ = build(cfg)
  points = list(itertools.product(*[v for _, v in grid]))
  hypers = [dataclasses.replace(base, **dict(zip([k for k, _ in grid], pt))) for pt in points]
  lanes = [h for h in hypers for _ in range(a.seeds)]
  keys = jax.random.split(jax.random.PRNGKey(cfg.seed), a.seeds)
  keys = np.concatenate([keys] * len(points))
  _, m = jax.jit(jax.vmap(trainer.train))(keys, stack_hypers(lanes))
  succ = np.asarray(m["success"]).reshape(len(points), a.seeds, -1, len(env.eval_goal_names))
  names = env.eval_goal_names
  print(f"{trainer.cfg.total_steps} steps, {a.seeds} seeds per point; mean final (best) success")
  print("  ".join(f"{k:>10s}" for k, _ in grid) + "  " + "  ".join(f"{g:>12s}" for g in names))
  for pt, s in zip(points, succ):
    cells = [f"{s[:, -1, gi].mean():5.2f} ({s[:, :, gi].max(1).mean():4.2f})"
             for gi in range(len(names))]
    print("  ".join(f"{v:10.2f}" for v in pt) + "  " + "  ".join(f"{c:>12s}" for c in cells))


if __name__ == "__main__":
  main()
