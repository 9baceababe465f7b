"""Reading and summarising a run's results: statistics across seeds and the two figures.

Shared by run.py (which writes them after every evaluation) and compare.py.
"""

from __future__ import annotations

import os

import numpy as np
from scipy import stats

from hirl_jax.run_folder import write_atomically


def rows_up_to(rows, at_step: int, folder: str) -> list[dict]:
  """A run's rows up to env step `at_step`, which must be one of its evaluations (ValueError
  naming the folder and its last step otherwise): compare.py's and pool.py's --at-step."""
  if at_step not in {r["step"] for r in rows}:
    raise ValueError(f"--at-step {at_step}: {folder} has no evaluation at that step "
                     f"(its last is {max(r['step'] for r in rows)})")
  return [r for r in rows if r["step"] <= at_step]


def seed_stats(values, n_boot: int = 2000, seed: int = 0) -> dict:
  """Mean, interquartile mean and a bootstrap 95 % CI of the mean across seeds."""
  x = np.asarray(values, float)
  rng = np.random.default_rng(seed)
  boots = rng.choice(x, size=(n_boot, len(x)), replace=True).mean(1)
  lo, hi = np.percentile(boots, [2.5, 97.5])
  return {"mean": float(x.mean()), "iqm": float(stats.trim_mean(x, 0.25)),
          "ci95": [float(lo), float(hi)]}


def iqm_difference(a, b, n_boot: int = 10000, seed: int = 0) -> dict:
  """IQM(a) - IQM(b) across seeds (e.g. final success of HiRL and of HIRO), a bootstrap 95 % CI
  of it (each run's seeds resampled on their own), and the two-sided Mann-Whitney U test's
  p-value (1.0 when every value is the same)."""
  a, b = np.asarray(a, float), np.asarray(b, float)
  rng = np.random.default_rng(seed)
  iqm = lambda x: stats.trim_mean(x, 0.25, axis=-1)
  boots = iqm(rng.choice(a, (n_boot, len(a)))) - iqm(rng.choice(b, (n_boot, len(b))))
  lo, hi = np.percentile(boots, [2.5, 97.5])
  same = np.ptp(np.concatenate([a, b])) == 0
  p = 1.0 if same else float(stats.mannwhitneyu(a, b, alternative="two-sided").pvalue)
  return {"diff": float(iqm(a) - iqm(b)), "ci95": [float(lo), float(hi)], "p": p}


def censored_times(steps, budget: int) -> np.ndarray:
  """Steps to success per seed, budget + 1 where a seed never got there or got there after
  `budget`: a value that ranks after every seed that did."""
  return np.array([budget + 1.0 if x is None or x > budget else float(x) for x in steps])


def time_to_success_difference(a, b, budget: int) -> dict:
  """Time to success compared across seeds: `a`, `b` are per-seed env steps of the first
  evaluation with success >= the threshold (`first_success`'s "steps"), None where a seed never
  got there. A seed that got there after `budget` counts as never (both runs are censored at the
  same step). Never-reached seeds tie with each other and rank after every reached one, so the
  two-sided Mann-Whitney U test on these values is Gehan's rank test for data censored at one
  time: unlike final success it tells an early solver from a late one. Returns the seeds that
  got there, the median steps of those (None if none), the p-value (1.0 when every value is
  the same) and `fisher_p`: Fisher's exact test, two-sided, on the counts alone (reached or not
  by `budget`), which ignores when."""
  ta, tb = censored_times(a, budget), censored_times(b, budget)
  got = lambda t: t <= budget
  med = lambda t: float(np.median(t[got(t)])) if got(t).any() else None
  both = np.concatenate([ta, tb])
  same = np.all(both == both[0])
  p = 1.0 if same else float(stats.mannwhitneyu(ta, tb, alternative="two-sided").pvalue)
  ra, rb = int(got(ta).sum()), int(got(tb).sum())
  fisher = float(stats.fisher_exact([[ra, len(ta) - ra], [rb, len(tb) - rb]]).pvalue)
  return {"reached": [ra, rb], "median_steps": [med(ta), med(tb)], "p": p, "fisher_p": fisher}


def seed_streams(config: dict) -> list[tuple[int, int, int]]:
  """Each seed's PRNG stream as (root seed, seeds split from it, index), in the run's seed
  order, from its config.yaml: seed i of a run is `jax.random.split(PRNGKey(seed), seeds)[i]`,
  and a pool's seeds are its runs' in the order pooled. Two runs whose lists are equal started
  each seed from the same key, so their seeds pair (compare.py --paired)."""
  if "pooled_from" in config:
    return [(int(r["seed"]), len(r["seeds"]), i) for r in config["pooled_from"]
            for i in range(len(r["seeds"]))]
  return [(int(config["seed"]), int(config["seeds"]), i) for i in range(int(config["seeds"]))]


def sign_test(a, b) -> dict:
  """Paired per-seed values: how many pairs have a > b (`wins`), a < b (`losses`), a == b
  (`ties`), and the exact two-sided sign test's p on the untied pairs (binomial, 1/2; 1.0 when
  every pair ties)."""
  a, b = np.asarray(a, float), np.asarray(b, float)
  if a.shape != b.shape:
    raise ValueError(f"sign_test: {a.size} values against {b.size}; pairs need as many")
  wins, losses = int((a > b).sum()), int((a < b).sum())
  p = float(stats.binomtest(wins, wins + losses, 0.5).pvalue) if wins + losses else 1.0
  return {"wins": wins, "losses": losses, "ties": int(a.size - wins - losses), "p": p}


def paired_reached(a, b, budget: int) -> dict:
  """Paired seeds' first success (`first_success` steps, None where never, after `budget`
  counted as never): how many pairs got there in both runs, in the first only, in the other
  only, in neither, and the exact McNemar test's p (the sign test on the two discordant
  counts)."""
  ra = censored_times(a, budget) <= budget
  rb = censored_times(b, budget) <= budget
  t = sign_test(ra, rb)
  return {"both": int((ra & rb).sum()), "first_only": t["wins"], "other_only": t["losses"],
          "neither": int((~ra & ~rb).sum()), "p": t["p"]}


def seed_model(kind: str, mean: float, sd: float = 0.0):
  """A model of per-seed final success, for power estimates: `draw(rng, shape)`.
  - "solve": each seed solves the goal (1.0) with probability `mean`, else fails (0.0): the
    all-or-nothing seeds of the ant and point tasks;
  - "beta": a continuous spread, Beta with this `mean` and `sd` (sd**2 < mean (1 - mean))."""
  if not 0.0 <= mean <= 1.0:
    raise ValueError(f"mean={mean}: a success rate, allowed 0 to 1")
  if kind == "solve":
    return lambda rng, shape: (rng.random(shape) < mean).astype(float)
  if kind == "beta":
    if not 0.0 < sd ** 2 < mean * (1 - mean):
      raise ValueError(f"sd={sd}: a Beta with mean {mean} needs 0 < sd < "
                       f"{np.sqrt(mean * (1 - mean)):.3f}")
    k = mean * (1 - mean) / sd ** 2 - 1
    return lambda rng, shape: rng.beta(mean * k, (1 - mean) * k, shape)
  raise ValueError(f"kind={kind!r}: allowed 'solve', 'beta'")


def empirical_model(values):
  """A model that draws seeds from a pilot run's own per-seed values, with replacement (a
  bootstrap: the pilot's difference taken as the true one). `values` may be final successes or
  `censored_times` (never = budget + 1)."""
  v = np.asarray(values, float)
  if v.size == 0:
    raise ValueError("empirical_model: no values")
  return lambda rng, shape: rng.choice(v, size=shape)


def mann_whitney_power(draw_a, draw_b, n: int, alpha: float = 0.05, sims: int = 4000,
                       seed: int = 0) -> float:
  """The share of `sims` simulated comparisons of n seeds against n (draw_*: seed_model) in
  which the two-sided Mann-Whitney U test (compare.py's) gives p < alpha. A comparison whose
  2n values are all equal counts as not detected, as compare.py reports p = 1 for it."""
  rng = np.random.default_rng(seed)
  a, b = draw_a(rng, (sims, n)), draw_b(rng, (sims, n))
  ab = np.concatenate([a, b], axis=1)
  tied = np.ptp(ab, axis=1) == 0
  p = np.ones(sims)
  if (~tied).any():
    p[~tied] = stats.mannwhitneyu(a[~tied], b[~tied], alternative="two-sided", axis=1).pvalue
  return float((p < alpha).mean())


def seeds_for_power(draw_a, draw_b, power: float = 0.8, alpha: float = 0.05,
                    n_max: int = 512, sims: int = 4000, seed: int = 0) -> int | None:
  """The smallest n (seeds per algorithm, from 2 up to n_max, doubling then bisecting) at
  which `mann_whitney_power` reaches `power`; None if n_max does not."""
  pw = lambda n: mann_whitney_power(draw_a, draw_b, n, alpha, sims, seed)
  lo, hi = 1, 2
  while pw(hi) < power:
    if hi >= n_max:
      return None
    lo, hi = hi, min(2 * hi, n_max)
  while hi - lo > 1:
    mid = (lo + hi) // 2
    lo, hi = (lo, mid) if pw(mid) >= power else (mid, hi)
  return hi


FIRST_SUCCESS_THRESHOLD = 0.8  # "time to success" is the first evaluation at >= 0.8


def first_success(rows, goal_names, seeds, threshold: float = FIRST_SUCCESS_THRESHOLD) -> dict:
  """Per eval goal, lists over seeds: the env steps and the wall-clock seconds (the `seconds`
  column; None in runs written before it existed) of the first evaluation whose success is
  >= `threshold`, or None where no evaluation reached it."""
  out = {g: {"steps": [None] * seeds, "seconds": [None] * seeds} for g in goal_names}
  for r in sorted(rows, key=lambda r: r["step"]):
    f = out[r["goal"]]
    if r["success"] >= threshold and f["steps"][r["seed"]] is None:
      f["steps"][r["seed"]] = r["step"]
      f["seconds"][r["seed"]] = r.get("seconds")
  return out


def steal_summary(rows) -> dict | None:
  """How much of the machine's CPU time its hypervisor took while a run's `seconds` counted:
  metrics.csv's `steal` column (one share per seed and block) averaged over the blocks, each
  weighted by its wall-clock seconds (a seed's first block from 0): {"mean", "max", "blocks"}.
  None where no block has a reading (runs made before the column, or where /proc/stat could
  not be read). Minutes to success taken under steal time are slower than the machine's own."""
  by_seed = {}
  for r in rows:  # one row per goal: a block is (seed, step)
    if r.get("seconds") is not None:
      by_seed.setdefault(r["seed"], {})[r["step"]] = (r["seconds"], r.get("steal"))
  shares, weights = [], []
  for blocks in by_seed.values():
    before = 0.0
    for step in sorted(blocks):
      seconds, steal = blocks[step]
      if steal is not None:
        shares.append(steal)
        weights.append(max(seconds - before, 0.0))
      before = seconds
  if not shares:
    return None
  w = np.asarray(weights)
  mean = float(np.dot(shares, w) / w.sum()) if w.sum() > 0 else float(np.mean(shares))
  return {"mean": mean, "max": float(max(shares)), "blocks": len(shares)}


def describe_machine(entry: dict) -> str:
  """One machine.json entry in words: 'AMD EPYC (family 25 model 17; avx2, avx512f), 2 cores,
  jax 0.10.2', and where JAX ran elsewhere than on that CPU its backend and device, e.g.
  ', on gpu (NVIDIA H100 80GB HBM3)'."""
  cpu = entry.get("cpu") or "unknown CPU"
  ids = (f"family {entry['cpu_family']} model {entry['cpu_model']}"
         if entry.get("cpu_family") is not None and entry.get("cpu_model") is not None else "")
  isa = ", ".join(entry.get("isa") or [])
  inside = "; ".join(x for x in (ids, isa) if x)
  cores, backend = entry.get("cores"), entry.get("backend")
  return (cpu + (f" ({inside})" if inside else "")
          + (f", {cores} core{'' if cores == 1 else 's'}" if cores is not None else "")
          + (f", jax {entry['jax']}" if entry.get("jax") else "")
          + (f", on {backend} ({entry.get('device')})" if backend not in (None, "cpu") else ""))


def clock_seeds(config: dict) -> int | None:
  """How many seeds ran at once on the wall clock that a run's `seconds` column counts, from
  its config.yaml: `seeds` for a vmapped run; 1 for a seed on its own (a seed process of
  workers > 1, one core each; only_seed; a brax run, whose seeds run one after another, each on
  its own clock); for a pool, the value its runs share, or None where they differ or where the
  pool was made before pool.py recorded it. Minutes to success compare only between runs with
  the same value (and like CPUs)."""
  if "pooled_from" in config:
    vals = {r.get("clock_seeds") for r in config["pooled_from"]}
    return vals.pop() if len(vals) == 1 else None
  if (config.get("workers", 1) > 1 or config.get("only_seed") is not None
      or str(config["algo"]).startswith("brax_")):
    return 1
  return config["seeds"]


def summarize(rows, goal_names, seeds) -> dict:
  """final_success and best_success per eval goal (lists over seeds), plus their statistics,
  and `first_success` (see there) with its threshold."""
  final = {g: [0.0] * seeds for g in goal_names}
  best = {g: [0.0] * seeds for g in goal_names}
  last_step = max(r["step"] for r in rows)
  for r in rows:
    g, s = r["goal"], r["seed"]
    best[g][s] = max(best[g][s], r["success"])
    if r["step"] == last_step:
      final[g][s] = r["success"]
  return {"final_success": final, "best_success": best,
          "stats": {"final_success": {g: seed_stats(v) for g, v in final.items()},
                    "best_success": {g: seed_stats(v) for g, v in best.items()}},
          "first_success": first_success(rows, goal_names, seeds),
          "first_success_threshold": FIRST_SUCCESS_THRESHOLD,
          "step": last_step, "seeds": seeds}


def tail_success(rows, goal, k: int) -> list[float]:
  """Each seed's mean success over its last k evaluations on one eval goal (over seeds in
  order): how well a goal is held at the end, where final success is one noisy reading and
  best success a lucky one. ValueError if a seed has fewer than k evaluations."""
  steps, success = curves(rows, goal)
  if len(steps) < k:
    raise ValueError(f"--tail {k}: only {len(steps)} evaluations up to step {steps[-1]}")
  return [float(v) for v in success[-k:].mean(axis=0)]


def curves(rows, goal):
  """steps (E,), success (E, seeds) for one eval goal."""
  steps = sorted({r["step"] for r in rows})
  seeds = sorted({r["seed"] for r in rows})
  table = {(r["step"], r["seed"]): r["success"] for r in rows if r["goal"] == goal}
  return np.array(steps), np.array([[table[s, k] for k in seeds] for s in steps])


def _steps_label(x, _pos=None) -> str:
  """Tick labels for env steps: 48k, 1.5M."""
  return f"{x / 1e6:g}M" if abs(x) >= 1e6 else f"{x / 1e3:g}k" if abs(x) >= 1e3 else f"{x:g}"


def plot_learning_curves(runs, path):
  """runs: [(label, rows)]. Success vs env steps, mean and bootstrap 95 % CI across seeds, one
  panel per eval goal (the paper's Figure 5 layout)."""
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  import matplotlib.ticker  # noqa: F401  (matplotlib.ticker.FuncFormatter below)

  goals = list(dict.fromkeys(r["goal"] for r in runs[0][1]))
  fig, axes = plt.subplots(1, len(goals), figsize=(4.2 * len(goals), 3.4), squeeze=False)
  for ax, g in zip(axes[0], goals):
    for label, rows in runs:
      steps, succ = curves(rows, g)
      ci = np.array([seed_stats(s)["ci95"] for s in succ])
      ax.plot(steps, succ.mean(1), label=f"{label} ({succ.shape[1]} seeds)")
      ax.fill_between(steps, ci[:, 0], ci[:, 1], alpha=0.25)
    ax.set(title=f"eval goal ({g})", xlabel="env steps per seed", ylabel="success rate",
           ylim=(-0.03, 1.03))
    ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(_steps_label))
    ax.grid(alpha=0.3)
  axes.flat[0].legend(fontsize=8)
  fig.tight_layout()
  write_atomically(path, lambda f: fig.savefig(f, format="png", dpi=100), binary=True)
  plt.close(fig)


def plot_best_final(runs, path):
  """runs: [(label, summary)]. Best and final success per seed for each algorithm and eval goal
  (the paper's Figure 6 layout): one dot per seed, in ascending order across its bar so that
  seeds with the same value (most are 0 or 1) stay countable, and a bar at the mean."""
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt

  goals = list(runs[0][1]["final_success"])
  width = max(4.2, 1.2 * len(runs))  # per panel: room for each run's label
  tilt = len(runs) > 3  # labels tilted where they would overlap
  stacked = len(runs) > 6  # a sweep's panels one above the other, not a strip too wide to read
  shape = (len(goals), 1) if stacked else (1, len(goals))
  fig, axes = plt.subplots(*shape, figsize=(width * shape[1], 4.6 * shape[0]), squeeze=False)
  for ax, g in zip(axes.flat, goals):
    for i, (label, summ) in enumerate(runs):
      for j, key in enumerate(("best_success", "final_success")):
        x = i * 3 + j
        v = np.asarray(summ[key][g])
        ax.bar(x, v.mean(), color=f"C{j}", alpha=0.5, label=key.split("_")[0] if i == 0 else None)
        ax.scatter(x + np.linspace(-0.3, 0.3, len(v)), np.sort(v), color=f"C{j}", s=8, zorder=3)
    ax.set_xticks([i * 3 + 0.5 for i in range(len(runs))],
                  [l.replace(" (", "\n(") for l, _ in runs], fontsize=7,  # "algo\n(folder)"
                  rotation=30 if tilt else 0, ha="right" if tilt else "center")
    ax.set(title=f"eval goal ({g})", ylabel="success rate", ylim=(-0.03, 1.05))
  axes.flat[0].legend(fontsize=8)
  fig.tight_layout()
  write_atomically(path, lambda f: fig.savefig(f, format="png", dpi=100), binary=True)
  plt.close(fig)


LOGGERS = ("csv", "tensorboard")  # `logger=`: metrics.csv is always written; tensorboard adds
# event files beside it


def tag(goal: str) -> str:
  """An eval goal's name as a TensorBoard tag part ("16,0" -> "16_0")."""
  return goal.replace(",", "_")


class TensorBoardLog:
  """The rows of metrics.csv as TensorBoard scalars: one event folder per seed,
  OUT/tensorboard/seed_<s>/, tags eval/<goal>/<column> for the per-goal columns (the goal's
  "," as "_", which TensorBoard tags cannot hold: eval/16_0/success) and train/<column> for
  the rest (losses, seconds; once per step), at x = env steps. tensorboardX's writer needs no
  TensorFlow."""

  GOAL_COLUMNS = ("success", "any_success", "return", "final_distance")

  def __init__(self, out: str, seeds: int):
    from tensorboardX import SummaryWriter
    self.writers = [SummaryWriter(os.path.join(out, "tensorboard", f"seed_{s}"))
                    for s in range(seeds)]

  def write(self, rows) -> None:
    seen = set()
    for r in rows:
      w = self.writers[r["seed"]]
      for k in self.GOAL_COLUMNS:
        if r.get(k) is not None:
          w.add_scalar(f"eval/{tag(r['goal'])}/{k}", r[k], r["step"])
      if (r["seed"], r["step"]) not in seen:
        seen.add((r["seed"], r["step"]))
        for k, v in r.items():
          if k not in self.GOAL_COLUMNS and k not in ("step", "seed", "goal") and v is not None:
            w.add_scalar(f"train/{k}", v, r["step"])
    for w in self.writers:
      w.flush()

  def close(self) -> None:
    for w in self.writers:
      w.close()


def read_tensorboard(folder: str) -> dict:
  """{tag: [(step, value)]} from the event files in `folder` (TFRecord framing: length, its
  CRC, the Event proto, its CRC), for checking what TensorBoardLog wrote."""
  import struct
  from tensorboardX.proto import event_pb2
  out: dict = {}
  for name in sorted(os.listdir(folder)):
    if "tfevents" not in name:
      continue
    with open(os.path.join(folder, name), "rb") as f:
      data = f.read()
    i = 0
    while i < len(data):
      (n,) = struct.unpack("<Q", data[i:i + 8])
      ev = event_pb2.Event.FromString(data[i + 12:i + 12 + n])
      i += 12 + n + 4
      for v in ev.summary.value:
        out.setdefault(v.tag, []).append((int(ev.step), float(v.simple_value)))
  return out
