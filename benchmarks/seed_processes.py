"""A seed sweep on a CPU: every seed vmapped in one process (`workers=1`, the peer) against one
process per seed pinned to its own core (`workers=N`), in alternating rounds.

    python benchmarks/seed_processes.py [--rounds 3] [--workers N] [overrides ...]

Each case is a whole `experiments/run.py` process (evaluations, checkpoints and result files
included, as a user runs it) with the overrides given (default: HIRO on pointswitchback, 4
seeds, 24k env steps each), timed from start to exit, and its steady rate between its first
and last evaluation (what a long sweep approaches: each seed process starts up and loads its
programs, ~18 s here by wall minus steps over the steady rate, which a short run feels). Every case runs once first, untimed, to
fill the persistent compilation cache, so the rounds time loading, not compiling. The rounds
alternate between the cases, so the machine's drift falls on both alike. Prints every round's
wall time and env steps/s (all seeds together), then each case's median and the median of its
per-round ratio to the vmapped run.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
DEFAULT = ["env=pointswitchback", "algo=hiro", "seeds=4", "steps=24000", "eval_every=6000"]


def steady_rate(out, workers, seeds):
  """Env steps/s of all seeds together between each run's first and last evaluation (so
  without start-up and loading): the vmapped run's `seconds` column directly; with workers,
  each seed process's own rate, times the processes that run at once."""
  from hirl_jax import run_folder

  def rate(rows):
    first, last = min(r["step"] for r in rows), max(r["step"] for r in rows)
    t = {r["step"]: r["seconds"] for r in rows}
    return (last - first) / (t[last] - t[first])

  if workers == 1:
    return seeds * rate(run_folder.read_rows(os.path.join(out, "metrics.csv")))
  rates = [rate(run_folder.read_rows(os.path.join(out, f"seed-{s}", "metrics.csv")))
           for s in range(seeds)]
  return min(workers, seeds) * statistics.median(rates)


def one_run(overrides, workers, tmp, tag, seeds):
  """(wall seconds, steady env steps/s) of one run.py process."""
  out = os.path.join(tmp, tag)
  cmd = [sys.executable, os.path.join(ROOT, "experiments", "run.py"), *overrides,
         f"workers={workers}", f"out={out}"]
  t = time.perf_counter()
  r = subprocess.run(cmd, capture_output=True, text=True)
  wall = time.perf_counter() - t
  if r.returncode:
    raise RuntimeError(f"{' '.join(cmd)} failed:\n{r.stderr[-2000:]}")
  return wall, steady_rate(out, workers, seeds)


def main():
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--rounds", type=int, default=3)
  p.add_argument("--workers", type=int, default=len(os.sched_getaffinity(0)))
  p.add_argument("overrides", nargs="*", help="run.py key=value overrides")
  a = p.parse_args()
  kv = dict(o.split("=", 1) for o in DEFAULT + a.overrides)  # the user's overrides win
  overrides = [f"{k}={v}" for k, v in kv.items()]
  total = int(kv["seeds"]) * int(kv["steps"])
  cases = {"workers=1 (vmapped)": 1, f"workers={a.workers}": a.workers}
  print(f"run.py {' '.join(overrides)}; {total} env steps in all per run; "
        f"{len(os.sched_getaffinity(0))} cores")
  walls, steady = {c: [] for c in cases}, {c: [] for c in cases}
  seeds = int(kv["seeds"])
  with tempfile.TemporaryDirectory() as tmp:
    for c, w in cases.items():
      wall, _ = one_run(overrides, w, tmp, f"w{w}-warm", seeds)
      print(f"warm-up (compiles into the cache) {c}: {wall:.1f} s", flush=True)
    for r in range(a.rounds):
      for c, w in cases.items():
        wall, rate = one_run(overrides, w, tmp, f"w{w}-{r}", seeds)
        walls[c].append(wall)
        steady[c].append(rate)
        print(f"round {r + 1} {c:20s} {wall:7.1f} s {total / wall:8.1f} env steps/s "
              f"(steady {rate:7.1f})", flush=True)
  base, base_steady = walls[next(iter(cases))], steady[next(iter(cases))]
  print(f"\nmedian of {a.rounds} alternating rounds; wall: the whole process, start-up, loading "
        f"the compiled programs and evaluations included; steady: between the first and the "
        f"last evaluation")
  print(f"{'case':20s} {'wall s':>7s} {'env steps/s':>11s} {'x vmapped':>9s} "
        f"{'steady':>8s} {'x vmapped':>9s}")
  for c in cases:
    speedup = statistics.median(b / x for x, b in zip(walls[c], base))
    s_up = statistics.median(x / b for x, b in zip(steady[c], base_steady))
    print(f"{c:20s} {statistics.median(walls[c]):7.1f} {total / statistics.median(walls[c]):11.1f} "
          f"{speedup:9.2f} {statistics.median(steady[c]):8.1f} {s_up:9.2f}")


if __name__ == "__main__":
  main()
