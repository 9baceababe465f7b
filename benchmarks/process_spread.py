"""Is the trainer's speed a property of the process or of the hour? Windows within fresh processes.

    python benchmarks/process_spread.py [--rounds 6] [--windows 10] [--task antmaze]
        [--algo hiro] [--iters 20] [--set key=value ...] [--no-aslr]

Readings of the paper schedule at 1 seed have ranged 119-175 env steps/s between fresh
processes within an hour (docs/results/bench/xla_tunables-2026-12-20-epyc.txt), wider than any
flag's effect. Each round starts one fresh process per case; each process here is `train_throughput.py --case` timing `--windows` calls of
`--iters` training iterations one after another (each call's env steps/s, not only the best).
If the windows within a process agree and the processes do not, the process's own state (its
memory layout, where its threads run) sets the speed; if the windows within a process spread
as widely, it is the machine's load over time. `--no-aslr` alternates the processes with ones
started under `setarch <arch> -R` (address-space randomisation off: the same layout each time),
which tells whether the layout is what differs. Prints each process's windows, then per case
the median over processes of the within-process spread (max / min window) and the spread of
the per-process medians (max / min).
"""

from __future__ import annotations

import argparse
import platform
import statistics


from benchmarks.common import one_case, round_args


def main():
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  round_args(p, rounds=6)  # a round: one fresh process per case
  p.add_argument("--windows", type=int, default=10, help="timed calls within each process")
  p.add_argument("--no-aslr", action="store_true",
                 help="alternate with processes started with address-space randomisation off")
  a = p.parse_args()
  cases = {"ASLR on (default)": ()}
  if a.no_aslr:
    cases["ASLR off (setarch -R)"] = ("setarch", platform.machine(), "-R")
  wins = {c: [] for c in cases}
  for i in range(a.rounds):
    for c, prefix in cases.items():
      r = one_case(a.task, a.algo, "", a.set, a.iters, ["--windows", str(a.windows)],
                   prefix=prefix)
      w = r["window_sps"]
      wins[c].append(w)
      print(f"process {i + 1} {c:22s} median {statistics.median(w):6.1f}  min {min(w):6.1f}  "
            f"max {max(w):6.1f}  windows {' '.join(f'{x:.0f}' for x in w)}", flush=True)
  print(f"\n{a.task} {a.algo}, 1 seed, {a.rounds} processes per case, {a.windows} windows of "
        f"{a.iters} iterations each")
  print(f"{'case':22s} {'median env steps/s':>18s} {'within (max/min)':>16s} "
        f"{'between (max/min of medians)':>28s}")
  for c, ws in wins.items():
    meds = [statistics.median(w) for w in ws]
    within = statistics.median(max(w) / min(w) for w in ws)
    print(f"{c:22s} {statistics.median(meds):18.1f} {within:16.2f} {max(meds) / min(meds):28.2f}")


if __name__ == "__main__":
  main()
