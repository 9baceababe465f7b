"""What finishing the slow envs in a small batch (`solver_compact`, envs/solver.py) buys.

    python benchmarks/solver_compaction.py [--tasks antpush,antfall] [--batches 16,128] [--compacts 1,8,4]

For each task and batch size it times random-action rollouts with each `solver_compact`,
alternately in one process (this CPU drifts by +-15 %), and prints the median env steps/s and
the speed-up over `solver_compact=1`, which runs the whole batch until its slowest env is done.
"""

from __future__ import annotations

import argparse
import statistics


import jax  # noqa: E402

import envs  # noqa: E402
from benchmarks.common import compile_rollout, timed_rate


def main() -> None:
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--tasks", default="antpush,antfall")
  p.add_argument("--batches", default="16,128")
  p.add_argument("--compacts", default="1,8,4", help="the first is the baseline")
  p.add_argument("--steps", type=int, default=100)
  p.add_argument("--rounds", type=int, default=7)
  args = p.parse_args()
  compacts = [int(c) for c in args.compacts.split(",")]
  print(f"{'task':<9} {'batch':>5} " + " ".join(f"{'compact ' + str(c):>11}" for c in compacts)
        + " " + " ".join(f"{'x' + str(c):>6}" for c in compacts[1:]))
  for task in args.tasks.split(","):
    for b in [int(x) for x in args.batches.split(",")]:
      fns = [compile_rollout(envs.make(task, solver_compact=c), b, args.steps)[0] for c in compacts]
      rates = [[] for _ in compacts]
      for r in range(args.rounds):
        for i, fn in enumerate(fns):
          rates[i].append(timed_rate(fn, b, args.steps, jax.random.PRNGKey(10 + r)))
      gains = [statistics.median(x / y for x, y in zip(rates[i], rates[0]))
               for i in range(1, len(compacts))]
      print(f"{task:<9} {b:>5} " + " ".join(f"{statistics.median(x):>11.0f}" for x in rates)
            + " " + " ".join(f"{g:>6.2f}" for g in gains), flush=True)


if __name__ == "__main__":
  main()
