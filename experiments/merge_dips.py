"""Success by env steps since HiRL's last merge: does θ_h ← βθ_s + (1 − β)θ_h set the high level back?

    python experiments/merge_dips.py OUT1 OUT2 ... [--goal G ...] [--every N]
    python experiments/merge_dips.py OUT1 ... --falls 0.8 [--split 2400] [--goal G ...]

Each OUT is a folder run.py wrote. Merges end HiRL's phases at t_init + k t_student, k = 1 ..
⌊(budget − t_init) / t_student⌋ (`Trainer.n_phases`; the budget is `steps` rounded up to whole
evaluation blocks), read from the run's config.yaml. For every
evaluation after the first merge this takes the env steps since the last merge before or at it,
and prints, per such offset, the mean success over the chosen eval goals, seeds and evaluations,
with the number of (seed, goal, evaluation) rows behind it. A run without merges (hiro, td3) is
read on the phase clock its config's t_init and t_student would give: a control with no merges at
those steps. `--every N` also splits the run into windows of N env steps (β falls from
beta_start to beta_end over the merges, so later windows merge with a smaller β).

`--falls T` counts losses instead: for each seed and goal, every evaluation after the first
merge whose previous evaluation had success >= T is counted by its steps since the last merge,
and it "fell" when its own success is below T. `--split N` adds Fisher's exact test (two-sided)
of the fall rate at offsets below N against N and above: do held goals fall right after merges?

`--recovery N` pairs evaluations instead: for each seed, goal and merge m with an evaluation at
m and one at m + N before the next merge, the difference success(m + N) - success(m). It prints
their mean, how many are positive, negative and zero, and the two-sided sign test (binomial,
zeros left out): does the high level get better in the N steps after a merge? On a run without
merges the same phase clock is the control (learning alone raises later evaluations a little).
"""

import argparse
import collections
import os
import sys

import numpy as np


from experiments import results
from hirl_jax import run_folder


def run_merge_steps(c: dict) -> list[int]:
  """The merge steps of a run from its config.yaml (as a dict): `Trainer.merge_steps` of the
  trainer the runner builds from it (its budget is `steps` rounded up to whole eval blocks). For
  a run without phases (HIRO, a control) they are where HiRL's would be with the config's
  train.t_init and train.t_student."""
  from hirl_jax import algos
  _, trainer, _, _ = run_folder.build_from_config(c)
  if trainer.merge_steps or not trainer.cfg.hierarchical:
    return list(trainer.merge_steps)
  t = c["train"]
  hirl = algos.get_algo("hirl")
  hirl = type(hirl)(t_init=t.get("t_init", hirl.t_init), t_student=t.get("t_student", hirl.t_student))
  return list(hirl.merge_steps(trainer.cfg.total_steps))


def by_offset(rows, merges, goals, every=None) -> dict:
  """{(window, offset): (mean success, rows)} over the rows of `goals` evaluated at or after the
  first merge; offset = step minus the last merge at or before it; window = step // every (0
  without `every`)."""
  cells = collections.defaultdict(list)
  merges = sorted(merges)
  for r in rows:
    if r["goal"] not in goals or not merges or r["step"] < merges[0]:
      continue
    last = max(m for m in merges if m <= r["step"])
    window = r["step"] // every if every else 0
    cells[(window, r["step"] - last)].append(r["success"])
  return {k: (float(np.mean(v)), len(v)) for k, v in sorted(cells.items())}


def _series(rows, goals) -> dict:
  """{(seed, goal): {step: success}} over the rows of `goals`."""
  series = collections.defaultdict(dict)
  for r in rows:
    if r["goal"] in goals:
      series[(r["seed"], r["goal"])][r["step"]] = r["success"]
  return series


def falls_by_offset(rows, merges, goals, threshold) -> dict:
  """{offset: (held, fell)} over the rows of `goals`: for each (seed, goal) and each pair of
  consecutive evaluations (a, b) with b at or after the first merge and success at a >=
  `threshold`, offset = b minus the last merge at or before b; `held` counts such pairs and
  `fell` those whose success at b is below `threshold`."""
  merges = sorted(merges)
  series = _series(rows, goals)
  held, fell = collections.Counter(), collections.Counter()
  for s in series.values():
    steps = sorted(s)
    for a, b in zip(steps, steps[1:]):
      if not merges or b < merges[0] or s[a] < threshold:
        continue
      off = b - max(m for m in merges if m <= b)
      held[off] += 1
      fell[off] += s[b] < threshold
  return {off: (held[off], fell[off]) for off in sorted(held)}


def split_test(falls: dict, split: int) -> dict:
  """Falls before `split` steps since a merge against at or after it: counts and Fisher's exact
  test (two-sided) on them."""
  from scipy import stats
  early = [v for off, v in falls.items() if off < split]
  late = [v for off, v in falls.items() if off >= split]
  eh, ef = sum(h for h, _ in early), sum(f for _, f in early)
  lh, lf = sum(h for h, _ in late), sum(f for _, f in late)
  p = float(stats.fisher_exact([[ef, eh - ef], [lf, lh - lf]]).pvalue) if eh and lh else None
  return {"early": (eh, ef), "late": (lh, lf), "p": p}


def recovery(rows, merges, goals, after) -> list[float]:
  """success(m + after) - success(m) for each (seed, goal) of `goals` and each merge m with an
  evaluation at m and at m + after, m + after before the next merge."""
  merges = sorted(merges)
  series = _series(rows, goals)
  out = []
  for s in series.values():
    for i, m in enumerate(merges):
      nxt = merges[i + 1] if i + 1 < len(merges) else None
      if m in s and m + after in s and (nxt is None or m + after < nxt):
        out.append(s[m + after] - s[m])
  return out


def main(argv):
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("runs", nargs="+")
  p.add_argument("--goal", action="append", default=[],
                 help="an eval goal to pool, e.g. --goal 32,0 --goal 32,-16 (default: all of "
                      "the run's)")
  p.add_argument("--every", type=int, default=None,
                 help="also split by windows of this many env steps")
  p.add_argument("--falls", type=float, default=None, metavar="T",
                 help="count evaluations that fall below success T after one at or above it")
  p.add_argument("--split", type=int, default=None, metavar="N",
                 help="with --falls: Fisher's test of falls at < N steps since a merge vs later")
  p.add_argument("--recovery", type=int, default=None, metavar="N",
                 help="pair each merge's evaluation with the one N env steps later: mean "
                      "difference and sign test")
  a = p.parse_args(argv)
  if a.recovery is not None and (a.recovery <= 0 or a.falls is not None):
    print(f"merge_dips.py: --recovery {a.recovery}: must be a positive number of env steps, "
          f"without --falls", file=sys.stderr)
    return 2
  if a.falls is not None and not 0.0 < a.falls <= 1.0:
    print(f"merge_dips.py: --falls {a.falls}: must be a success level in (0, 1]",
          file=sys.stderr)
    return 2
  if a.split is not None and (a.falls is None or a.split <= 0):
    print(f"merge_dips.py: --split {a.split}: needs --falls and a positive number of env "
          f"steps", file=sys.stderr)
    return 2
  if a.every is not None and a.every <= 0:
    print(f"merge_dips.py: --every {a.every}: must be a positive number of env steps",
          file=sys.stderr)
    return 2
  import yaml
  for folder in a.runs:
    for f in ("config.yaml", "metrics.csv"):
      if not os.path.exists(os.path.join(folder, f)):
        print(f"merge_dips.py: {folder} is not a run folder (no {f})", file=sys.stderr)
        return 2
  for folder in a.runs:
    with open(os.path.join(folder, "config.yaml")) as f:
      c = yaml.safe_load(f)
    rows = run_folder.read_rows(os.path.join(folder, "metrics.csv"))
    names = list(dict.fromkeys(r["goal"] for r in rows))
    goals = a.goal or names
    unknown = [g for g in goals if g not in names]
    if unknown:
      print(f"merge_dips.py: --goal {' '.join(unknown)}: not an eval goal of {folder} "
            f"({'; '.join(names)})", file=sys.stderr)
      return 2
    t = c["train"]
    try:
      merges = run_merge_steps(c)
    except ValueError as e:  # e.g. a brax_* run: no TrainConfig to build
      print(f"merge_dips.py: {folder}: {e}", file=sys.stderr)
      return 2
    what = "merges" if c["algo"].startswith("hirl") else "phase ends with no merge (a control)"
    seeds = len({r["seed"] for r in rows})  # a workers run's finished seeds, not its config's
    print(f"{c['algo']} ({os.path.basename(os.path.normpath(folder))}), {seeds} seeds, "
          f"goals {'; '.join(goals)}; {len(merges)} {what} every {t['t_student']} steps from "
          f"{merges[0] if merges else '-'}")
    if a.recovery is not None:
      diffs = recovery(rows, merges, set(goals), a.recovery)
      if not diffs:
        print(f"  no merge with evaluations at it and {a.recovery} steps later")
        continue
      t = results.sign_test(diffs, np.zeros(len(diffs)))
      print(f"  success {a.recovery} steps after a merge minus at it: mean "
            f"{np.mean(diffs):+.3f} over {len(diffs)} (seed, goal, merge); {t['wins']} up, "
            f"{t['losses']} down, {t['ties']} equal; sign test p = {t['p']:.2g}")
      continue
    if a.falls is not None:
      _print_falls(falls_by_offset(rows, merges, set(goals), a.falls), a.falls, a.split)
      continue
    table = by_offset(rows, merges, set(goals), a.every)
    if not table:
      print("  no evaluation after the first merge")
    print(f"  {'window' if a.every else '':>16s} {'steps since merge':>17s} {'success':>8s} "
          f"{'rows':>5s}")
    for (w, off), (m, n) in table.items():
      win = f"{w * a.every}-{(w + 1) * a.every}" if a.every else ""
      print(f"  {win:>16s} {off:17d} {m:8.2f} {n:5d}")
  return 0


def _print_falls(falls, threshold, split):
  print(f"  {'steps since merge':>17s} {'held before':>11s} {'fell':>5s} {'share':>6s}"
        f"   (held: previous evaluation >= {threshold:g}; fell: this one below it)")
  for off, (h, f) in falls.items():
    print(f"  {off:17d} {h:11d} {f:5d} {f / h:6.2f}")
  h, f = sum(v[0] for v in falls.values()), sum(v[1] for v in falls.values())
  print(f"  {'all':>17s} {h:11d} {f:5d} {f / h if h else 0.0:6.2f}")
  if split is not None:
    t = split_test(falls, split)
    (eh, ef), (lh, lf) = t["early"], t["late"]
    p = "-" if t["p"] is None else f"{t['p']:.2g}"
    print(f"  fell at < {split} steps since a merge: {ef}/{eh}; at >= {split}: {lf}/{lh}; "
          f"Fisher p = {p}")


if __name__ == "__main__":
  sys.exit(main(sys.argv[1:]))
