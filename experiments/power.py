"""How many seeds a comparison needs: the power of compare.py's Mann-Whitney U test, simulated.

    python experiments/power.py [--diff 0.2] [--seeds 8] [--power 0.8] [--alpha 0.05] [RUN ...]

For each model of per-seed final success (results.seed_model) it prints the seeds per
algorithm at which a difference of `diff` in mean final success is detected (p < alpha) in a
share `power` of comparisons, and the smallest difference (in steps of 0.05) that `seeds`
seeds detect that often. The models:
- "solve", each seed solving the goal or not, at base rates 0.1 and 0.4 (0.4 against 0.6 is
  the hardest case for a 0.2 difference);
- "beta", a continuous spread, at sd 0.15 and 0.3;
- for each RUN folder given (run.py's) and each eval goal: both models with that run's mean
  and sd of final success across seeds as the base.

    python experiments/power.py --pair RUN_A RUN_B [--power 0.8] [--alpha 0.05]

With `--pair`, two pilot runs of one task: per eval goal, the seeds per algorithm that compare.py's
two rank tests need to detect the difference the pilots show, by bootstrap from the pilots' own
seeds (results.empirical_model): on final success, and on the steps to the first evaluation at
>= 0.8 (results.time_to_success_difference, both censored at the shorter run's budget). A pilot
of 8 seeds gives a rough effect, so the seed counts are rough too.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np


from experiments import results  # noqa: E402


def _cases(runs):
  cases = [("solve", 0.1, 0.0, "assumed"), ("solve", 0.4, 0.0, "assumed"),
           ("beta", 0.4, 0.15, "assumed"), ("beta", 0.4, 0.3, "assumed")]
  for run in runs:
    with open(os.path.join(run, "summary.json")) as f:
      final = json.load(f)["final_success"]
    for goal, v in final.items():
      m, sd = float(np.mean(v)), float(np.std(v, ddof=1)) if len(v) > 1 else 0.0
      where = f"{os.path.basename(os.path.normpath(run))} {goal} ({len(v)} seeds)"
      cases.append(("solve", m, 0.0, where))
      cases.append(("beta", m, sd, where))
  return cases


def _pair(run_a, run_b, a) -> None:
  summ = []
  for run in (run_a, run_b):
    with open(os.path.join(run, "summary.json")) as f:
      summ.append(json.load(f))
  budget = min(s["step"] for s in summ)
  name = lambda r: os.path.basename(os.path.normpath(r))
  print(f"{name(run_a)} against {name(run_b)}: Mann-Whitney U, two-sided, alpha {a.alpha}, "
        f"power {a.power}, {a.sims} bootstrap comparisons per point, budget {budget} steps")
  print(f"{'goal':8} {'final mean':>15} {'seeds (final)':>13} {'reached':>9} "
        f"{'seeds (time to success)':>23}")
  for goal in summ[0]["final_success"]:
    if goal not in summ[1]["final_success"]:
      continue
    final = [s["final_success"][goal] for s in summ]
    times = [results.censored_times(s["first_success"][goal]["steps"], budget) for s in summ]
    cells = []
    for v in (final, times):
      n = results.seeds_for_power(results.empirical_model(v[0]), results.empirical_model(v[1]),
                                  a.power, a.alpha, sims=a.sims)
      cells.append(str(n) if n else "> 512")
    reached = "/".join(str(int((t <= budget).sum())) for t in times)
    means = "/".join(f"{np.mean(v):.2f}" for v in final)
    print(f"{goal:8} {means:>15} {cells[0]:>13} {reached:>9} {cells[1]:>23}")


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("runs", nargs="*", help="run folders whose seeds' spread to use")
  p.add_argument("--diff", type=float, default=0.2)
  p.add_argument("--seeds", type=int, default=8)
  p.add_argument("--power", type=float, default=0.8)
  p.add_argument("--alpha", type=float, default=0.05)
  p.add_argument("--sims", type=int, default=2000)
  p.add_argument("--pair", nargs=2, metavar=("RUN_A", "RUN_B"),
                 help="seeds needed to detect the difference two pilot runs show")
  a = p.parse_args(argv)
  for k in ("diff", "power", "alpha"):
    if not 0.0 < getattr(a, k) < 1.0:
      p.error(f"--{k}={getattr(a, k)}: allowed strictly between 0 and 1")
  if a.seeds < 2:
    p.error(f"--seeds={a.seeds}: allowed 2 or more")
  if a.pair:
    _pair(*a.pair, a)
    return 0
  print(f"Mann-Whitney U, two-sided, alpha {a.alpha}, power {a.power}, {a.sims} simulations "
        f"per point")
  print(f"{'model':6} {'base':>5} {'sd':>5}  {'seeds for +' + format(a.diff, 'g'):>14}  "
        f"{'detectable at ' + str(a.seeds):>16}  from")
  for kind, m, sd, where in _cases(a.runs):
    base = min(m, 1.0 - a.diff)  # the other algorithm's mean is base + diff
    if kind == "beta" and not 0.0 < sd ** 2 < min(base * (1 - base), (base + a.diff) * (
        1 - base - a.diff)):
      print(f"{kind:6} {base:5.2f} {sd:5.2f}  {'-':>14}  {'-':>16}  {where}: no Beta with "
            f"this mean and sd (all-or-nothing seeds: see solve)")
      continue
    draw = lambda mean: results.seed_model(kind, mean, sd)
    n = results.seeds_for_power(draw(base), draw(base + a.diff), a.power, a.alpha, sims=a.sims)
    detect = next((d for d in np.arange(0.05, 1.0 - base + 1e-9, 0.05)
                   if (kind == "solve" or sd ** 2 < (base + d) * (1 - base - d))
                   and results.mann_whitney_power(draw(base), draw(min(base + d, 1.0)),
                                                  a.seeds, a.alpha, a.sims) >= a.power), None)
    print(f"{kind:6} {base:5.2f} {sd:5.2f}  {n if n else '> 512':>14}  "
          f"{'+' + format(detect, '.2f') if detect is not None else 'none':>16}  {where}")
  return 0


if __name__ == "__main__":
  sys.exit(main())
