"""Does an XLA:CPU runtime flag speed up training? Alternating A/B rounds in fresh processes.

    python benchmarks/xla_flags.py [--rounds 3] [--task antmaze] [--algo hiro]
        [--flags xla_cpu_use_onednn=true ...] [--set key=value ...]

Name each flag without its leading `--` (argparse would read `--xla_...` as an option of its
own); the script adds it. `--tunables glibc.malloc.hugetlb=1` (a GLIBC_TUNABLES value, read by
glibc when a process starts) runs every flag, the baseline included, both without and with it.

XLA reads XLA_FLAGS once per process, so each case is `train_throughput.py --case` (iterations
of collection and every update at the paper's schedule, 1 seed, no evaluation) in a fresh
process with the flag set, and the rounds alternate between the flags so that the machine's
drift falls on all of them alike. Prints each round's env steps/s and, per flag, the median and
the median of its per-round ratio to the baseline (no flag) measured in the same round.
None of these flags changes the maths beyond the order of a matmul's float sums.
"""

from __future__ import annotations

import argparse
from benchmarks.common import alternating_rounds, round_args

DEFAULT_FLAGS = (
    "--xla_cpu_use_onednn=true",
    "--xla_cpu_multi_thread_eigen=false",
    "--xla_cpu_experimental_xnn_graph_fusion_mode=XNN_GRAPH_FUSION_MODE_GREEDY",
)


def main():
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  round_args(p)
  p.add_argument("--flags", nargs="+", default=list(DEFAULT_FLAGS))
  p.add_argument("--tunables", default="", help="a GLIBC_TUNABLES value: each flag without and with it")
  a = p.parse_args()
  flags = [f.strip() if f.strip().startswith("--") else "--" + f.strip() for f in a.flags]
  cases = {}
  for f in [""] + flags:
    for t in dict.fromkeys(["", a.tunables]):
      cases[(f or "(no flag)") + (f" GLIBC_TUNABLES={t}" if t else "")] = (f, a.set, (), t)
  alternating_rounds(cases, a.rounds, a.task, a.algo, a.iters, f"{a.task} {a.algo}, 1 seed")


if __name__ == "__main__":
  main()
