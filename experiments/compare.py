"""Overlays runs (e.g. hirl vs hiro vs hac vs td3) on one figure and prints one table.

    python experiments/compare.py OUT1 OUT2 ... [--out compare] [--at-step N] [--paired]
        [--tail K]

Each OUT is a folder run.py wrote. Writes <out>/learning_curves.png and <out>/best_final.png
and prints final and best success (mean, IQM, 95 % CI across seeds) per run and eval goal, and
the time to success: how many seeds reached success >= 0.8 at some evaluation, and the median
env steps and wall-clock minutes (the run's `seconds` column, compile included) of their first
such evaluation, then the same medians over all seeds, those that never got there counting as
last (`time_to_success_all`: the figure to hold a target against), beside the run's clock
(`results.clock_seeds`: how many seeds shared that clock; minutes compare only between runs
with the same one), the machine each run's minutes were measured on (`run_folder.machines`, its machine.json), and
how much CPU time the machine's hypervisor took from each run (`results.steal_summary`, from
metrics.csv's `steal` column). With two or more runs it then prints, per eval goal, each other run against the
first: the difference in IQM final and best success (first minus other) with a bootstrap 95 %
CI and the Mann-Whitney U test's p-value across seeds, and the time to success compared by a
rank test (`results.time_to_success_difference`: seeds that never reached 0.8 rank last, both
runs censored at the shorter one's last evaluation) and by Fisher's exact test on the counts
of seeds that got there.

`--tail K` also prints, per run and eval goal, the mean success over each seed's last K
evaluations (`results.tail_success`; with `--at-step`, the last K up to it): how well a goal is
held at the end, where final success is one reading and best success a lucky one. With two or
more runs it compares each with the first as above (IQM difference, bootstrap CI, Mann-Whitney p).

`--paired`, for runs whose seed i started from the same PRNG key (the same root `seed` and
`seeds`, or pools of such runs in the same order; `results.seed_streams`), also reads seed i of
each run against seed i of the first: per eval goal, the pairs where the first run's final
success is higher, lower or tied, with the exact sign test's p, and the pairs that reached
success >= 0.8 in both runs, the first only, the other only or neither, with the exact McNemar
test's p. Algorithms share a seed's streams only as far as they draw the same numbers (HiRL and
HIRO: up to the student), so a paired reading is a sharper view of the same seeds, not a
second experiment.
"""

import argparse
import json
import os
import sys

import numpy as np


from experiments import results  # noqa: E402
from hirl_jax import run_folder


def _shown(path: str) -> str:
  """`path` from the repository's root when it lies inside the repository (so a compare.txt
  committed with the figures names no machine's folders), else absolute."""
  root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
  full = os.path.abspath(path)
  return os.path.relpath(full, root) if full.startswith(root + os.sep) else full


def load_config(folder) -> dict:
  import yaml
  with open(os.path.join(folder, "config.yaml")) as f:
    return yaml.safe_load(f)


def label_of(folder, config) -> str:
  return f"{config['algo']} ({os.path.basename(os.path.normpath(folder))})"


def time_to_success(summary, goal) -> tuple[int, str, str]:
  """(seeds that reached the threshold, median steps, median minutes) for one eval goal; '-'
  where no seed reached it, or where the run predates the `seconds` column."""
  first = summary.get("first_success", {}).get(goal, {"steps": [], "seconds": []})
  steps = [x for x in first["steps"] if x is not None]
  secs = [x for x in first["seconds"] if x is not None]
  med = lambda v: float(np.median(v))
  return (len(steps), f"{med(steps):.0f}" if steps else "-",
          f"{med(secs) / 60:.1f}" if secs else "-")


def time_to_success_all(summary, goal) -> tuple[str, str]:
  """(median steps, median minutes) over all of a run's seeds for one eval goal, a seed that
  never reached the threshold counting as later than any that did: 'never' where the median
  falls on such a seed (half or more of the seeds never got there), '-' where the run predates
  the `seconds` column. Where every seed reached it this is time_to_success's median; where
  some did not, that one (over the seeds that got there) is the flattering figure and this the
  one to hold a target against."""
  first = summary.get("first_success", {}).get(goal, {"steps": [], "seconds": []})

  def med(values, fmt):  # never-reached seeds rank last, as in results.time_to_success_difference
    if not values:
      return "-"
    v = np.sort(results.censored_times(values, np.inf))
    n = len(v)
    m = v[n // 2] if n % 2 else (v[n // 2 - 1] + v[n // 2]) / 2
    return "never" if np.isinf(m) else fmt.format(m)

  reached = [s is not None for s in first["steps"]]
  clocked = all(t is not None for t, r in zip(first["seconds"], reached) if r)
  minutes = [None if t is None else t / 60 for t in first["seconds"]]
  return med(first["steps"], "{:.0f}"), med(minutes, "{:.1f}") if clocked else "-"


def _print_tails(labels, summaries, tails, k, w) -> None:
  """--tail K: each run's mean success over its seeds' last K evaluations, and each other run
  against the first."""
  print(f"\nheld: each seed's mean success over its last {k} evaluations")
  print(f"{'run':{w}s} {'goal':8s} {'up to':>8s} {'mean':>5s} {'IQM':>5s}  per seed")
  for label, s, t in zip(labels, summaries, tails):
    for g, v in t.items():
      st = results.seed_stats(v)
      print(f"{label:{w}s} {g:8s} {s['step']:8d} {st['mean']:5.2f} {st['iqm']:5.2f}  "
            + " ".join(f"{x:.2f}" for x in v))
  if len(labels) > 1:
    print(f"against {labels[0]} (its IQM of the held means minus each run's; bootstrap 95 % CI; "
          "Mann-Whitney U p across seeds):")
    print(f"{'run':{w}s} {'goal':8s} {'held diff':>9s} {'95% CI':>13s} {'p':>6s}")
    for label, t in zip(labels[1:], tails[1:]):
      for g, v in t.items():
        if g in tails[0]:
          d = results.iqm_difference(tails[0][g], v)
          print(f"{label:{w}s} {g:8s} {d['diff']:+9.2f} {d['ci95'][0]:+6.2f}/{d['ci95'][1]:+5.2f} "
                f"{d['p']:6.3f}")


def main(argv):
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("runs", nargs="+")
  p.add_argument("--out", default="compare")
  p.add_argument("--at-step", type=int, default=None,
                 help="compare every run at this env step (its rows up to it), e.g. a common "
                      "budget of runs that went on for different lengths")
  p.add_argument("--paired", action="store_true",
                 help="also compare seed i of each run with seed i of the first (runs whose "
                      "seeds share their PRNG keys)")
  p.add_argument("--tail", type=int, default=None, metavar="K",
                 help="also print each seed's mean success over its last K evaluations")
  a = p.parse_args(argv)
  if a.tail is not None and a.tail < 1:
    print(f"compare.py: --tail {a.tail}: must be a positive number of evaluations",
          file=sys.stderr)
    return 2
  for r in a.runs:
    for f in ("config.yaml", "metrics.csv", "summary.json"):
      if not os.path.exists(os.path.join(r, f)):
        print(f"compare.py: {r} is not a run folder (no {f})", file=sys.stderr)
        return 2
  configs = [load_config(r) for r in a.runs]
  if a.paired:
    if len(a.runs) < 2:
      print("compare.py: --paired needs two or more runs", file=sys.stderr)
      return 2
    first = results.seed_streams(configs[0])
    for r, c in zip(a.runs[1:], configs[1:]):
      if results.seed_streams(c) != first:
        print(f"compare.py: --paired: {r}'s seeds do not start from {a.runs[0]}'s keys "
              f"({_roots(c)} against {_roots(configs[0])}); pairs need the same root seed "
              f"and seed count", file=sys.stderr)
        return 2
  labels = [label_of(r, c) for r, c in zip(a.runs, configs)]
  clocks = [results.clock_seeds(c) for c in configs]
  w = max(34, *map(len, labels))  # the run column's width
  rows = [run_folder.read_rows(os.path.join(r, "metrics.csv")) for r in a.runs]
  summaries = []
  for r in a.runs:
    with open(os.path.join(r, "summary.json")) as f:
      summaries.append(json.load(f))
  if a.at_step is not None:
    for i, (r, rs) in enumerate(zip(a.runs, rows)):
      try:
        rows[i] = results.rows_up_to(rs, a.at_step, r)
      except ValueError as e:
        print(f"compare.py: {e}", file=sys.stderr)
        return 2
      goals = list(summaries[i]["final_success"])
      summaries[i] = results.summarize(rows[i], goals, summaries[i]["seeds"])
  tails = None
  if a.tail is not None:
    try:
      tails = [{g: results.tail_success(rs, g, a.tail) for g in s["final_success"]}
               for rs, s in zip(rows, summaries)]
    except ValueError as e:
      print(f"compare.py: {e}", file=sys.stderr)
      return 2
  os.makedirs(a.out, exist_ok=True)
  results.plot_learning_curves(list(zip(labels, rows)), os.path.join(a.out, "learning_curves.png"))
  results.plot_best_final(list(zip(labels, summaries)), os.path.join(a.out, "best_final.png"))
  print(f"{'run':{w}s} {'goal':8s} {'steps':>8s} {'seeds':>5s} {'final mean':>10s} {'IQM':>5s} "
        f"{'95% CI':>11s} {'best mean':>9s} {'reached':>7s} {'steps to':>9s} {'min to':>7s} {'all: steps':>10s} {'min':>6s} {'clock':>5s}")
  for label, s, clock in zip(labels, summaries, clocks):
    for g in s["final_success"]:
      f, b = s["stats"]["final_success"][g], s["stats"]["best_success"][g]
      n, steps, minutes = time_to_success(s, g)
      all_steps, all_minutes = time_to_success_all(s, g)
      print(f"{label:{w}s} {g:8s} {s['step']:8d} {s['seeds']:5d} {f['mean']:10.2f} "
            f"{f['iqm']:5.2f} {f['ci95'][0]:5.2f}-{f['ci95'][1]:4.2f} {b['mean']:9.2f} "
            f"{str(n) + '/' + str(s['seeds']):>7s} {steps:>9s} {minutes:>7s} "
            f"{all_steps:>10s} {all_minutes:>6s} "
            f"{'?' if clock is None else str(clock):>5s}")
  print("reached: seeds with success >= 0.8 at some evaluation; steps to, min to: the median "
        "over those seeds of the first such evaluation's env steps and wall-clock minutes; "
        "all: steps, min: the same medians over all seeds, a seed that never reached it counting "
        "as last ('never': half or more of the seeds never did); "
        "clock: how many seeds ran at once on the clock behind min to (1: a seed on its own, "
        "e.g. a seed process of workers=N on its own core; N: N seeds vmapped in one program; "
        "?: a pool of runs with different clocks, or one made before pools recorded them)")
  if len(set(clocks)) > 1 or None in clocks:
    print("min to: these runs' clocks differ or are unknown, so their minutes do not compare; "
          "steps to does")
  print("machine: what each run's minutes were measured on (machine.json); minutes compare "
        "between like machines")
  for label, r in zip(labels, a.runs):
    names = list(dict.fromkeys(results.describe_machine(m) for m in run_folder.machines(r)))
    print(f"  {label:{w}s} " + ("; ".join(names) if names else
                                "not recorded (a run made before machine.json)"))
  print("steal: the share of the machine's CPU time its hypervisor took, over each run's "
        "blocks weighted by their seconds (metrics.csv's `steal`); minutes taken under it are "
        "slower than the machine's own")
  for label, rs in zip(labels, rows):
    st = results.steal_summary(rs)
    print(f"  {label:{w}s} " + ("not recorded (a run made before the column)" if st is None else
                                f"mean {st['mean']:.1%}, max {st['max']:.1%} "
                                f"over {st['blocks']} blocks"))
  if tails is not None:
    _print_tails(labels, summaries, tails, a.tail, w)
  if len(a.runs) > 1:
    print(f"\nagainst {labels[0]} ({labels[0]}'s IQM minus each run's, so > 0 where {labels[0]} "
          "is ahead; bootstrap 95 % CI; Mann-Whitney U p across seeds):")
    if min(s["seeds"] for s in summaries) < 5:
      print("(fewer than 5 seeds in a run: its bootstrap CI understates the uncertainty; "
            "the rank test's p is the figure to read, and with 2 seeds against 2 it is never small)")
    print(f"{'run':{w}s} {'goal':8s} {'final diff':>10s} {'95% CI':>13s} {'p':>6s} "
          f"{'best diff':>9s} {'95% CI':>13s} {'p':>6s} {'reached':>9s} {'p':>6s} {'Fisher p':>8s}")
    for label, s in zip(labels[1:], summaries[1:]):
      for g in s["final_success"]:
        if g not in summaries[0]["final_success"]:
          continue
        cells = []
        for key in ("final_success", "best_success"):
          d = results.iqm_difference(summaries[0][key][g], s[key][g])
          cells.append(f"{d['diff']:+.2f} {d['ci95'][0]:+6.2f}/{d['ci95'][1]:+5.2f} {d['p']:6.3f}")
        budget = min(summaries[0]["step"], s["step"])
        t = results.time_to_success_difference(summaries[0]["first_success"][g]["steps"],
                                                s["first_success"][g]["steps"], budget)
        n0, n1 = t["reached"]
        cells.append(f"{n0}/{summaries[0]['seeds']}:{n1}/{s['seeds']} {t['p']:6.3f} "
                     f"{t['fisher_p']:8.3f}")
        print(f"{label:{w}s} {g:8s} {cells[0]:>31s} {cells[1]:>30s} {cells[2]:>25s}")
    print("reached, p: seeds of the first run and of this one with success >= 0.8 by the "
          "shorter run's last evaluation, and the rank test's p on the steps to get there "
          "(never = last); Fisher p: Fisher's exact test on those counts alone")
  if a.paired:
    _print_paired(labels, summaries, w)
  print(f"figures in {_shown(a.out)}/")
  return 0


def _roots(config) -> str:
  """Where a run's seeds come from, for --paired's refusal: its root seed and seed count, or
  those of each run in a pool."""
  if "pooled_from" in config:
    n = lambda r: f"{len(r['seeds'])} seed{'' if len(r['seeds']) == 1 else 's'}"
    return "a pool of " + ", ".join(f"seed={r['seed']} ({n(r)})" for r in config["pooled_from"])
  return f"seed={config['seed']}, seeds={config['seeds']}"


def _print_paired(labels, summaries, w):
  print(f"\npaired by seed against {labels[0]} (seed i of both runs from the same PRNG key; "
        "exact two-sided tests):")
  print(f"{'run':{w}s} {'goal':8s} {'final higher/lower/tied':>23s} {'sign p':>7s} "
        f"{'reached both/first/other/neither':>32s} {'McNemar p':>9s}")
  for label, s in zip(labels[1:], summaries[1:]):
    n = min(summaries[0]["seeds"], s["seeds"])  # workers runs: the seeds 0..k-1 finished
    if n < max(summaries[0]["seeds"], s["seeds"]):
      print(f"{label}: seeds 0-{n - 1} only, the ones both runs have finished")
    for g in s["final_success"]:
      if g not in summaries[0]["final_success"]:
        continue
      t = results.sign_test(summaries[0]["final_success"][g][:n], s["final_success"][g][:n])
      budget = min(summaries[0]["step"], s["step"])
      r = results.paired_reached(summaries[0]["first_success"][g]["steps"][:n],
                                 s["first_success"][g]["steps"][:n], budget)
      final = f"{t['wins']}/{t['losses']}/{t['ties']}"
      reached = "/".join(str(r[k]) for k in ("both", "first_only", "other_only", "neither"))
      print(f"{label:{w}s} {g:8s} {final:>23s} {t['p']:7.3f} {reached:>32s} {r['p']:9.3f}")
  print("higher/lower: pairs where the first run's seed ends above/below this run's twin; "
        "first/other: pairs where only that run's seed reached success >= 0.8")


if __name__ == "__main__":
  sys.exit(main(sys.argv[1:]))
