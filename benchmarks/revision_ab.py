"""Is this checkout's trainer as fast as another revision's? Alternating rounds of
benchmarks/train_throughput.py in each source tree, fresh processes, same arguments.

    python benchmarks/revision_ab.py REV [--rounds 2] -- [train_throughput.py arguments]
    python benchmarks/revision_ab.py e825cc1 -- --envs antmaze --seeds 1 --algo hiro,hirl \\
        --no-compile --set num_envs=4 --set segments_per_iter=1 --set 'goal_space="xy"' \\
        --set hidden_lo=[128,128] --set hidden_hi=[128,128] --set correction_random=4

REV is checked out in a temporary git worktree (removed afterwards). The rounds alternate
REV, this checkout, REV, ... so that drift in the machine's speed (steal time) falls on both.
Prints each (task, algo, seeds) row's env steps/s per seed in every round, the medians and the
ratio this checkout / REV. The train_throughput.py arguments must mean the same in both trees.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def throughput_rows(tree: str, args: list[str]) -> dict:
  """(task, algo, seeds) -> env steps/s per seed, from one train_throughput.py run in `tree`."""
  env = {**os.environ, "PYTHONPATH": tree}
  out = subprocess.run([sys.executable, os.path.join(tree, "benchmarks", "train_throughput.py"),
                        *args], cwd=tree, env=env, capture_output=True, text=True)
  if out.returncode:
    raise SystemExit(f"revision_ab.py: train_throughput.py failed in {tree}:\n{out.stderr[-2000:]}")
  rows = {}
  for line in out.stdout.splitlines():
    f = line.split()
    if len(f) >= 4 and f[2].isdigit():
      try:
        rows[f[0], f[1], int(f[2])] = float(f[3])
      except ValueError:
        continue
  return rows


def main(argv=None) -> int:
  argv = sys.argv[1:] if argv is None else argv
  ours, theirs = (argv[:argv.index("--")], argv[argv.index("--") + 1:]) if "--" in argv else (
      argv, [])
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("rev", help="the git revision to compare against")
  p.add_argument("--rounds", type=int, default=2, help="runs per tree")
  a = p.parse_args(ours)
  if a.rounds < 1:
    p.error(f"--rounds {a.rounds}: must be >= 1")
  with tempfile.TemporaryDirectory() as tmp:
    base = os.path.join(tmp, "base")
    subprocess.run(["git", "-C", ROOT, "worktree", "add", "--detach", "-q", base, a.rev],
                   check=True)
    try:
      runs = {"rev": [], "here": []}
      for r in range(a.rounds):
        for name, tree in (("rev", base), ("here", ROOT)):
          runs[name].append(throughput_rows(tree, theirs))
          print(f"round {r + 1} {name}: {runs[name][-1]}", flush=True)
    finally:
      subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force", base], check=False)
  print(f"{'task':10s} {'algo':6s} {'seeds':>5s} {a.rev[:12]:>12s} {'this tree':>10s} "
        f"{'ratio':>6s}   (env steps/s per seed, median of {a.rounds})")
  for key in runs["rev"][0]:
    old = statistics.median(r[key] for r in runs["rev"])
    new = statistics.median(r[key] for r in runs["here"])
    print(f"{key[0]:10s} {key[1]:6s} {key[2]:5d} {old:12.1f} {new:10.1f} {new / old:6.3f}")
  return 0


if __name__ == "__main__":
  sys.exit(main())
