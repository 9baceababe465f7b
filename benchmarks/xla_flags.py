"""Does an XLA:CPU runtime flag speed up training? Alternating A/B rounds in fresh processes.

    python benchmarks/xla_flags.py [--rounds 3] [--task antmaze] [--algo hiro]
        [--flags "--xla_cpu_use_onednn=true" ...] [--set key=value ...]

XLA reads XLA_FLAGS once per process, so each case is `train_throughput.py --case` (iterations
of collection and every update at the paper's schedule, 1 seed, no evaluation) in a fresh
process with the flag set, and the rounds alternate between the flags so that the machine's
drift falls on all of them alike. Prints each round's env steps/s and, per flag, the median and
the median of its per-round ratio to the baseline (no flag) measured in the same round.
None of these flags changes the maths beyond the order of a matmul's float sums.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

DEFAULT_FLAGS = (
    "--xla_cpu_use_onednn=true",
    "--xla_cpu_multi_thread_eigen=false",
    "--xla_cpu_experimental_xnn_graph_fusion_mode=XNN_GRAPH_FUSION_MODE_GREEDY",
)


def one_case(task, algo, flag, sets, iters):
  case = json.dumps({"task": task, "algo": algo, "seeds": 1})
  cmd = [sys.executable, os.path.join(os.path.dirname(__file__), "train_throughput.py"),
         "--case", case, "--iters", str(iters)] + sum((["--set", s] for s in sets), [])
  env = dict(os.environ, XLA_FLAGS=" ".join(f for f in (os.environ.get("XLA_FLAGS", ""), flag) if f))
  out = subprocess.run(cmd, capture_output=True, text=True, env=env)
  if out.returncode:
    raise RuntimeError(f"flag {flag!r} failed:\n{out.stderr[-2000:]}")
  return json.loads(out.stdout.strip().splitlines()[-1])["sps_per_seed"]


def main():
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--rounds", type=int, default=3)
  p.add_argument("--task", default="antmaze")
  p.add_argument("--algo", default="hiro")
  p.add_argument("--iters", type=int, default=20)
  p.add_argument("--flags", nargs="+", default=list(DEFAULT_FLAGS))
  p.add_argument("--set", action="append", default=[], help="TrainConfig field=json value")
  a = p.parse_args()
  flags = [""] + a.flags
  sps = {f: [] for f in flags}
  for r in range(a.rounds):
    for f in flags:
      sps[f].append(one_case(a.task, a.algo, f, a.set, a.iters))
      print(f"round {r + 1} {f or '(no flag)':72s} {sps[f][-1]:7.1f} env steps/s", flush=True)
  print(f"\n{a.task} {a.algo}, 1 seed, median of {a.rounds} alternating rounds")
  print(f"{'flag':72s} {'env steps/s':>11s} {'x baseline':>10s}")
  for f in flags:
    ratio = statistics.median(x / b for x, b in zip(sps[f], sps[""]))
    print(f"{f or '(no flag)':72s} {statistics.median(sps[f]):11.1f} {ratio:10.2f}")


if __name__ == "__main__":
  main()
