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


def one_case(task, algo, flag, sets, iters, args=(), tunables="", prefix=()) -> dict:
  """`train_throughput.py --case` in a fresh process, with XLA flag `flag`, TrainConfig `--set`
  values `sets`, extra command-line `args` and GLIBC_TUNABLES `tunables` (none if empty), the
  process started through the command `prefix` if given (e.g. `setarch x86_64 -R`): its result
  dict (sps_per_seed, flops, ...)."""
  case = json.dumps({"task": task, "algo": algo, "seeds": 1})
  cmd = [*prefix, sys.executable, os.path.join(os.path.dirname(__file__), "train_throughput.py"),
         "--case", case, "--iters", str(iters), *args] + sum((["--set", s] for s in sets), [])
  env = dict(os.environ, XLA_FLAGS=" ".join(f for f in (os.environ.get("XLA_FLAGS", ""), flag) if f))
  if tunables:
    env["GLIBC_TUNABLES"] = ":".join(t for t in (os.environ.get("GLIBC_TUNABLES", ""), tunables) if t)
  out = subprocess.run(cmd, capture_output=True, text=True, env=env)
  if out.returncode:
    raise RuntimeError(f"case {flag!r} {list(args)} GLIBC_TUNABLES={tunables!r} "
                       f"prefix={list(prefix)} failed:\n{out.stderr[-2000:]}")
  return json.loads(out.stdout.strip().splitlines()[-1])


def alternating_rounds(cases: dict, rounds: int, task: str, algo: str, iters: int,
                       title: str, width: int = 72) -> dict:
  """cases: name -> (XLA flag, TrainConfig `--set` values[, extra train_throughput args[,
  GLIBC_TUNABLES]]), the first being the baseline. Runs `rounds` rounds, each case once per
  round in a fresh process; prints every round's env steps/s, then per case the median and the median per-round ratio to
  the baseline. Returns name -> the rounds' result dicts (`one_case`)."""
  runs = {c: [] for c in cases}
  for r in range(rounds):
    for c, (flag, sets, *args) in cases.items():
      runs[c].append(one_case(task, algo, flag, sets, iters, *args))
      print(f"round {r + 1} {c:{width}s} {runs[c][-1]['sps_per_seed']:7.1f} env steps/s",
            flush=True)
  sps = {c: [x["sps_per_seed"] for x in runs[c]] for c in cases}
  base = sps[next(iter(cases))]
  print(f"\n{title}, median of {rounds} alternating rounds")
  print(f"{'case':{width}s} {'env steps/s':>11s} {'x baseline':>10s}")
  for c in cases:
    ratio = statistics.median(x / b for x, b in zip(sps[c], base))
    print(f"{c:{width}s} {statistics.median(sps[c]):11.1f} {ratio:10.2f}")
  return runs


def round_args(p: argparse.ArgumentParser, rounds: int = 3) -> None:
  """The options every alternating-rounds script takes: --rounds, --task, --algo, --iters and
  --set (TrainConfig field=json value, all cases)."""
  p.add_argument("--rounds", type=int, default=rounds)
  p.add_argument("--task", default="antmaze")
  p.add_argument("--algo", default="hiro")
  p.add_argument("--iters", type=int, default=20)
  p.add_argument("--set", action="append", default=[], help="TrainConfig field=json value, all cases")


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
