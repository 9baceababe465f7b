"""Does a TrainConfig setting speed up training? Alternating A/B rounds in fresh processes.

    python benchmarks/config_ab.py --variant shared_first_layer=false [--variant "k=v;k2=v2" ...]
        [--rounds 3] [--task antmaze] [--algo hiro] [--iters 20] [--set key=value ...]

Each case is `train_throughput.py --case` (iterations of collection and every update at the
paper's schedule, 1 seed, no evaluation) in a fresh process: the baseline with only the `--set`
values, each variant with its own `k=v` pairs (`;`-separated) on top. The rounds alternate
between the cases, so the machine's drift falls on all of them alike. Prints each round's env
steps/s and, per case, the median and the median of its per-round ratio to the baseline.
"""

from __future__ import annotations

import argparse


from benchmarks.common import alternating_rounds, round_args


def main():
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--variant", action="append", required=True,
                 help="TrainConfig field=json value pairs, ';'-separated")
  round_args(p)
  a = p.parse_args()
  cases = {"(baseline)": ("", a.set)}
  for v in a.variant:
    pairs = [s.strip() for s in v.split(";") if s.strip()]
    bad = [s for s in pairs if "=" not in s]
    if bad:
      p.error(f"--variant {v!r}: {bad[0]!r} is not field=value")
    cases[v] = ("", a.set + pairs)
  alternating_rounds(cases, a.rounds, a.task, a.algo, a.iters,
                     f"{a.task} {a.algo}, 1 seed, sets {a.set or 'none'}", width=50)


if __name__ == "__main__":
  main()
