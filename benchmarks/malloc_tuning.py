"""Does `hirl_jax.runtime.tune_malloc` speed up training? Alternating rounds in fresh processes.

    python benchmarks/malloc_tuning.py [--rounds 5] [--task antmaze] [--algo hiro] [--iters 20]
        [--set key=value ...]

Each case is `train_throughput.py --case` (iterations of collection and every update at the
paper's schedule, 1 seed, no evaluation) in a fresh process: glibc malloc's defaults
(`--no-tune-malloc`) against `tune_malloc()` (what experiments/run.py sets). The rounds
alternate between the two, so the machine's drift falls on both alike. Prints each round's env
steps/s, then per case the median env steps/s and its per-round ratio to the defaults, the
median update FLOP rate against the 1024^3 matmul peak measured here before and after the
rounds, and the median minor page faults per env step (the kernel mapping in fresh pages: what
the tuning removes). The maths is the same: only where freed memory goes changes.
"""

from __future__ import annotations

import argparse
import statistics


from benchmarks.common import alternating_rounds, round_args


def main():
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  round_args(p, rounds=5)
  a = p.parse_args()
  from hirl_jax.runtime import tune_malloc
  from benchmarks.common import matmul_peaks
  tune_malloc()  # the peak as the tuned trainer sees it (its 4 MB result is above the default threshold)
  peaks = [matmul_peaks()[0]]
  cases = {"glibc malloc defaults": ("", a.set, ["--no-tune-malloc"]),
           "tune_malloc()": ("", a.set, [])}
  runs = alternating_rounds(cases, a.rounds, a.task, a.algo, a.iters,
                            f"{a.task} {a.algo}, 1 seed, sets {a.set or 'none'}", width=24)
  peaks.append(matmul_peaks()[0])
  peak = statistics.median(peaks)
  print(f"\n1024^3 matmul peak {peaks[0] / 1e9:.1f} GFLOP/s before the rounds, "
        f"{peaks[1] / 1e9:.1f} after")
  print(f"{'case':24s} {'updates GFLOP/s':>15s} {'% peak':>6s} {'faults per env step':>19s}")
  for c, rs in runs.items():
    flops = statistics.median(r["flops"] for r in rs)
    faults = statistics.median(r["faults_per_step"] for r in rs)
    print(f"{c:24s} {flops / 1e9:15.1f} {flops / peak:6.0%} {faults:19.0f}")


if __name__ == "__main__":
  main()
