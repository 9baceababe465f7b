"""How many times slower than Ant Maze each task steps, timed alternately in one process.

    python benchmarks/task_ratio.py [--tasks antpush,antfall] [--batches 1,16,128] [--rounds 5]

This CPU's speed drifts by +-15 % over minutes, so tasks timed one after another (as
`env_throughput.py` does) can differ by that much for no reason of their own. Here every round
times Maze and then each task once, on rollouts compiled beforehand, and the ratio is the median
over rounds of Maze's rate over the task's.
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
  p.add_argument("--batches", default="1,16,128")
  p.add_argument("--steps", type=int, default=100, help="env steps per env in each timed rollout")
  p.add_argument("--rounds", type=int, default=5)
  args = p.parse_args()
  names = ["antmaze"] + [t for t in args.tasks.split(",") if t != "antmaze"]
  print(f"{'batch':>5} " + " ".join(f"{n + ' steps/s':>16}" for n in names)
        + " " + " ".join(f"{n + ' x maze':>14}" for n in names[1:]))
  for b in [int(x) for x in args.batches.split(",")]:
    fns = [compile_rollout(envs.make(n), b, args.steps)[0] for n in names]
    rates = [[] for _ in names]
    for r in range(args.rounds):
      for i, fn in enumerate(fns):
        rates[i].append(timed_rate(fn, b, args.steps, jax.random.PRNGKey(10 + r)))
    ratios = [statistics.median(m / t for m, t in zip(rates[0], rates[i]))
              for i in range(1, len(names))]
    print(f"{b:>5} " + " ".join(f"{statistics.median(x):>16.0f}" for x in rates)
          + " " + " ".join(f"{x:>14.2f}" for x in ratios), flush=True)


if __name__ == "__main__":
  main()
