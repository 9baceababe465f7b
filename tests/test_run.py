"""experiments/run.py end to end on a tiny point-maze run, and its input checks.

The runner's mechanics (files, resume, SIGKILL, load_policy, compare, render) run on the point
maze's test double (tests/doubles.py: the point mass without MJX, compiled in half the time);
test_schedules.py trains the runner's own build of the real point maze."""

import csv
import json
import os
import shutil
import sys

import numpy as np
import pytest

from experiments import compare  # noqa: E402
from hirl_jax import run_folder, runtime
from doubles import FreePointMaze, free_point_maze  # noqa: E402
from experiments import render  # noqa: E402
from experiments import results  # noqa: E402
from experiments import run  # noqa: E402

from tiny import CLOCK_COLUMNS, TINY, without_clock as _without_clock


@pytest.fixture(scope="module", autouse=True)
def _on_the_double():
  with free_point_maze():
    yield


# The tiny run's cpu_times() readings, (steal, total) ticks, in order: its start and after each
# of its 2 blocks, 5 % of the first block's ticks stolen and 30 % of the second's. Synthetic, so
# that a run that wrote 0.0 or read steal wrongly fails on a host without steal too.
CPU_READINGS = [(100, 10_000), (150, 11_000), (450, 12_000)]
CPU_CALLS = []  # how many times the tiny run read them


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
  assert isinstance(run.build(run.compose(TINY + ["algo=hiro"]))[0], FreePointMaze)
  out = tmp_path_factory.mktemp("runs") / "hiro"
  with pytest.MonkeyPatch.context() as mp:
    mp.setattr(run, "cpu_times", lambda: CPU_CALLS.append(1) or CPU_READINGS[len(CPU_CALLS) - 1])
    assert run.main(TINY + ["algo=hiro", f"out={out}"]) == 0
  return out


def test_tiny_run_writes_every_file(tiny_run):
  out = tiny_run
  summary = json.loads((out / "summary.json").read_text())
  goals = ["16,0", "16,16", "0,16"]
  for key in ("final_success", "best_success"):
    assert sorted(summary[key]) == sorted(goals)
    for g in goals:
      assert len(summary[key][g]) == 2 and all(0.0 <= v <= 1.0 for v in summary[key][g])
      st = summary["stats"][key][g]
      assert st["ci95"][0] <= st["mean"] <= st["ci95"][1] and 0.0 <= st["iqm"] <= 1.0
  for g in goals:
    assert all(b >= f for b, f in zip(summary["best_success"][g], summary["final_success"][g]))
  with open(out / "metrics.csv") as f:
    rows = list(csv.DictReader(f))
  assert len(rows) == 2 * 2 * 3  # evaluations x seeds x goals
  assert {"step", "seed", "goal", "success", "any_success", "return", "lo_critic",
          "hi_critic", "lo_actor", "hi_actor"} <= set(rows[0])
  for f in ("config.yaml", "learning_curves.png", "best_final.png"):
    assert (out / f).stat().st_size > 0, f
  assert sorted(os.listdir(out / "checkpoints")) == ["1", "2", "digest-1.json", "digest-2.json"]
  # what ran it: one start, from step 0
  assert json.loads((out / "machine.json").read_text()) == [{"from_step": 0,
                                                             **run_folder.this_machine()}]


def test_plots_are_redrawn_at_the_end_and_at_most_every_plot_every_s(monkeypatch):
  """The runner writes metrics.csv and summary.json after every block, the plots only when
  they are PLOT_EVERY_S old (or the run is) and at the run's end or stop."""
  clock = [100.0]
  monkeypatch.setattr(run.time, "perf_counter", lambda: clock[0])
  plots = run._Plots()
  assert not plots.due(final=False)
  clock[0] += run.PLOT_EVERY_S - 1
  assert not plots.due(final=False)
  clock[0] += 1
  assert plots.due(final=False) and not plots.due(final=False)
  assert plots.due(final=True)


def test_seconds_and_first_success(tiny_run):
  """metrics.csv's `seconds` is the wall-clock of each evaluation since the run started,
  compile included (so > 0 at the first and increasing); summary.json's first_success holds, per
  goal and seed, the step and the seconds of the first evaluation at success >= 0.8, recomputed
  here from the rows."""
  summary = json.loads((tiny_run / "summary.json").read_text())
  rows = run_folder.read_rows(str(tiny_run / "metrics.csv"))
  secs = {r["step"]: r["seconds"] for r in rows}
  assert len({(r["step"], r["seconds"]) for r in rows}) == 2  # one clock reading per evaluation
  assert 0 < secs[800] < secs[1600]
  assert summary["first_success_threshold"] == 0.8
  for g in ("16,0", "16,16", "0,16"):
    for s in (0, 1):
      hits = sorted(r["step"] for r in rows if r["goal"] == g and r["seed"] == s
                    and r["success"] >= 0.8)
      first = summary["first_success"][g]
      assert first["steps"][s] == (hits[0] if hits else None)
      assert first["seconds"][s] == (secs[hits[0]] if hits else None)


def test_steal_per_block(tiny_run):
  """metrics.csv's `steal` is, per evaluation, the share of the machine's CPU time stolen since
  the one before (the first: since the run started), from the run's cpu_times() readings."""
  rows = run_folder.read_rows(str(tiny_run / "metrics.csv"))
  assert len(CPU_CALLS) == 3  # the start and the 2 blocks
  for step, want in ((800, 0.05), (1600, 0.3)):
    assert {r["steal"] for r in rows if r["step"] == step} == {want}


def test_record_machine_appends_and_leaves_an_unreadable_file_as_it_is(tmp_path, capsys):
  run_folder.record_machine(str(tmp_path), 0)
  run_folder.record_machine(str(tmp_path), 800)
  here = run_folder.this_machine()
  assert {k: here[k] for k in runtime.machine_info()} == runtime.machine_info()
  assert here["backend"] == "cpu" and here["device"] == "cpu"
  assert json.loads((tmp_path / "machine.json").read_text()) == [{"from_step": 0, **here},
                                                                 {"from_step": 800, **here}]
  for text, words in (("{not json", "unreadable"), ('{"cpu": "x"}', "a dict, not a list")):
    (tmp_path / "machine.json").write_text(text)
    run_folder.record_machine(str(tmp_path), 1600)
    assert (tmp_path / "machine.json").read_text() == text
    err = capsys.readouterr().err
    assert "machine.json is unreadable" in err and words in err


def test_first_success_on_known_rows():
  rows = [{"step": st, "seconds": 10.0 * st, "seed": sd, "goal": g, "success": v}
          for st, sd, g, v in [(2, 0, "a", 0.9), (1, 0, "a", 0.79), (3, 0, "a", 1.0),
                               (1, 1, "a", 0.8), (2, 1, "a", 0.2),
                               (1, 0, "b", 0.0), (2, 0, "b", 0.5), (1, 1, "b", 0.0)]]
  rows.append({"step": 2, "seconds": None, "seed": 1, "goal": "b", "success": 1.0})  # no clock
  f = results.first_success(rows, ["a", "b"], 2)
  assert f == {"a": {"steps": [2, 1], "seconds": [20.0, 10.0]},
               "b": {"steps": [None, 2], "seconds": [None, None]}}
  n, steps, minutes = compare.time_to_success({"first_success": f}, "a")
  assert (n, steps, minutes) == (2, "2", "0.2")  # median of 1, 2 steps; of 10, 20 s = 0.25 min
  assert compare.time_to_success_all({"first_success": f}, "a") == ("2", "0.2")  # all reached
  assert compare.time_to_success({"first_success": f}, "b")[:2] == (1, "2")
  assert compare.time_to_success_all({"first_success": f}, "b") == ("never", "-")  # 1 of 2; no clock
  three = {"g": {"steps": [100, None, 300], "seconds": [60.0, None, 180.0]}}
  assert compare.time_to_success({"first_success": three}, "g") == (2, "200", "2.0")
  assert compare.time_to_success_all({"first_success": three}, "g") == ("300", "3.0")  # never last
  four = {"g": {"steps": [400, None, 100, 200], "seconds": [240.0, None, 60.0, 120.0]}}
  assert compare.time_to_success_all({"first_success": four}, "g") == ("300", "3.0")  # 200, 400
  two_of_four = {"g": {"steps": [None, 100, None, 200], "seconds": [None, 60.0, None, 120.0]}}
  assert compare.time_to_success_all({"first_success": two_of_four}, "g") == ("never", "never")


def test_compare_names_its_figures_from_the_repository_root(tmp_path):
  """A compare.txt committed under docs/results/ names its figures' folder from the repository's
  root, whichever checkout made it; a folder outside the repository stays absolute."""
  root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
  inside = os.path.join(root, "docs", "results", "x")
  assert compare._shown(inside) == os.path.join("docs", "results", "x")
  assert compare._shown(str(tmp_path / "cmp")) == str(tmp_path / "cmp")


def test_best_final_stacks_its_panels_for_a_sweep(tmp_path):
  """Fig. 6's panels sit side by side for a few runs and one above the other for a sweep's many
  (more than 6), where a strip of three ever wider panels was too wide to read."""
  import matplotlib.image
  summ = {k: {"a": [0.0, 1.0], "b": [1.0, 1.0], "c": [0.0, 0.5]}
          for k in ("best_success", "final_success")}
  for n, tall in ((3, False), (7, True)):
    path = str(tmp_path / f"bf{n}.png")
    results.plot_best_final([(f"run{i}", summ) for i in range(n)], path)
    h, w = matplotlib.image.imread(path).shape[:2]
    assert (h > w) == tall, (n, h, w)


def test_iqm_difference_on_synthetic_seeds():
  """Known answers: the same seeds twice give 0 with a CI around it and p = 1; draws from one
  distribution give a CI that covers 0; well-separated ones a CI that excludes it, p < 0.001."""
  rng = np.random.default_rng(0)
  x = rng.uniform(0, 1, 8)
  same = results.iqm_difference(x, x)
  assert same["diff"] == 0.0 and same["ci95"][0] < 0 < same["ci95"][1] and same["p"] == 1.0
  alike = results.iqm_difference(rng.uniform(0, 1, 10), rng.uniform(0, 1, 10))
  assert alike["ci95"][0] < 0 < alike["ci95"][1] and alike["p"] > 0.05
  apart = results.iqm_difference(rng.uniform(0.7, 1.0, 8), rng.uniform(0.0, 0.3, 8))
  assert 0.4 < apart["ci95"][0] <= apart["diff"] <= apart["ci95"][1] < 1.0
  assert apart["p"] < 1e-3
  assert results.iqm_difference([0.0] * 4, [0.0] * 4)["p"] == 1.0  # all equal: no test to run
  # IQM, not the mean: one outlier seed of eight moves the mean, not the IQM
  a, b = [0.5] * 7 + [1.0], [0.5] * 8
  assert results.iqm_difference(a, b)["diff"] == 0.0


def test_time_to_success_rank_test_on_known_cases():
  """results.time_to_success_difference: the same seeds twice give p = 1; all 8 seeds of one run
  at 10k against none of the other's, or all at 10k against all at 90k (which final success
  cannot tell apart), give p < 0.001; a success after the budget counts as never; seeds that
  never got there rank after every seed that did, so 8 early seeds against 8 late ones with 4 of
  them never is separated too, while interleaved times are not."""
  early, never = [10_000] * 8, [None] * 8
  same = results.time_to_success_difference(early, early, 100_000)
  assert same == {"reached": [8, 8], "median_steps": [10_000.0, 10_000.0], "p": 1.0,
                  "fisher_p": 1.0}
  assert results.time_to_success_difference(never, never, 100_000)["p"] == 1.0
  apart = results.time_to_success_difference(early, never, 100_000)
  assert apart["reached"] == [8, 0] and apart["median_steps"] == [10_000.0, None]
  assert apart["p"] < 1e-3
  assert results.time_to_success_difference(early, [90_000] * 8, 100_000)["p"] < 1e-3
  late = results.time_to_success_difference(early, [90_000] * 8, 50_000)  # censored at 50k
  assert late["reached"] == [8, 0] and late["p"] == apart["p"]
  some = [20_000, 30_000, 40_000, 50_000, None, None, None, None]
  assert results.time_to_success_difference(early, some, 100_000)["p"] < 1e-3
  odd, even = [10_000 * k for k in range(1, 17, 2)], [10_000 * k for k in range(2, 17, 2)]
  assert results.time_to_success_difference(odd, even, 200_000)["p"] > 0.5  # interleaved
  # Fisher's exact test on the counts, by hand: 3 of 8 against 0 of 8 is p = 0.2 (the tables
  # with 3 reached in all as or less likely: 3:0 and 0:3, each C(8,3)/C(16,3) = 0.1); 6 of 16
  # against 0 of 16 is 2 C(16,6)/C(32,6) = 0.0177; 8 of 8 against 0 of 8 is 2/C(16,8)
  three = [200_000, 300_000, 500_000] + [None] * 5
  assert results.time_to_success_difference(three, never, 600_000)["fisher_p"] == pytest.approx(0.2)
  six = [100_000] * 6 + [None] * 10
  assert results.time_to_success_difference(six, [None] * 16, 600_000)["fisher_p"] == (
      pytest.approx(2 * 8008 / 906192))
  assert apart["fisher_p"] == pytest.approx(2 / 12870)
  assert late["fisher_p"] == apart["fisher_p"]  # counts by the budget: a late success is never


def test_power_of_the_rank_test_on_known_cases(tmp_path, capsys):
  """results.mann_whitney_power and seeds_for_power against known answers: with no difference
  the test fires at about alpha; all-or-nothing seeds at 0.4 against 0.6 need about
  2 (z_0.975 + z_0.8)^2 p(1 - p) / 0.2^2 = 98 seeds each (the normal approximation); Beta seeds
  0.6 apart are told apart with 4. experiments/power.py prints these for a run's spread."""
  from experiments import power
  beta = lambda m: results.seed_model("beta", m, 0.15)
  assert 0.03 < results.mann_whitney_power(beta(0.5), beta(0.5), 8) < 0.07
  solve = lambda m: results.seed_model("solve", m)
  assert results.mann_whitney_power(solve(0.4), solve(0.4), 16) < 0.07
  assert 85 <= results.seeds_for_power(solve(0.4), solve(0.6)) <= 112
  assert results.seeds_for_power(beta(0.2), beta(0.8)) <= 4
  assert results.seeds_for_power(solve(0.5), solve(0.5), n_max=64) is None  # never detected
  assert results.mann_whitney_power(solve(0.0), solve(0.0), 8) == 0.0  # all tied: p = 1
  with pytest.raises(ValueError, match="kind='gauss'.*'solve', 'beta'"):
    results.seed_model("gauss", 0.5)
  with pytest.raises(ValueError, match="sd=0.6"):
    results.seed_model("beta", 0.5, 0.6)
  run = tmp_path / "run"
  run.mkdir()
  (run / "summary.json").write_text(json.dumps({"final_success": {"16,0": [0.0, 1.0, 0.0, 1.0]}}))
  assert power.main([str(run), "--sims", "500"]) == 0
  out = capsys.readouterr().out
  assert "run 16,0 (4 seeds)" in out and len(out.strip().splitlines()) == 2 + 4 + 2
  # --pair: bootstrap from two pilots. 8 seeds all solved at 10k against 8 that never got there:
  # every draw is the same split, so the count is the n at which that split first gives
  # p < 0.05 (scipy's tie-corrected normal approximation: 0.19 at 2 against 2, 0.047 at 3), on
  # both tests. Identical pilots are never told apart.
  pilots = []
  for name, steps in (("early", [10_000] * 8), ("never", [None] * 8)):
    d = tmp_path / name
    d.mkdir()
    (d / "summary.json").write_text(json.dumps({
        "step": 50_000, "final_success": {"g": [1.0 if steps[0] else 0.0] * 8},
        "first_success": {"g": {"steps": steps, "seconds": [None] * 8}}}))
    pilots.append(str(d))
  assert power.main(["--pair", *pilots, "--sims", "200"]) == 0
  line = capsys.readouterr().out.strip().splitlines()[-1].split()
  assert line == ["g", "1.00/0.00", "3", "8/0", "3"], line
  assert power.main(["--pair", pilots[0], pilots[0], "--sims", "200"]) == 0
  line = capsys.readouterr().out.strip().splitlines()[-1].split()
  assert line == ["g", "1.00/1.00", ">", "512", "8/8", ">", "512"], line
  with pytest.raises(SystemExit):
    power.main(["--diff", "1.5"])
  assert "--diff=1.5: allowed strictly between 0 and 1" in capsys.readouterr().err


def test_resume_continues_from_the_checkpoint(tiny_run, tmp_path, capsys):
  """Replace the last checkpoint by one cut short and mark the first evaluation's rows:
  resuming must use checkpoint 1, keep those rows (not restart from scratch) and recompute the
  second evaluation exactly as the uninterrupted run did."""
  out = tmp_path / "copy"
  shutil.copytree(tiny_run, out)
  shutil.rmtree(out / "checkpoints" / "2")
  # checkpoint 2 cut short while being written: orbax's temporary folder, never renamed
  (out / "checkpoints" / "2.orbax-checkpoint-tmp-1765000000").mkdir()
  assert run.latest_checkpoint(str(out / "checkpoints")) == 1
  with open(out / "metrics.csv") as f:
    rows = list(csv.DictReader(f))
  for r in rows:
    if r["step"] == "800":
      r["return"] = "12345.0"
  with open(out / "metrics.csv", "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
  # the resumed run compiles nothing: it loads the fresh run's program from the compilation
  # cache (JAX records a cache miss only when it writes a new entry)
  import jax
  writes = []
  def count(event, **_):
    if event == "/jax/compilation_cache/cache_misses":
      writes.append(event)
  jax.monitoring.register_event_listener(count)
  try:
    assert run.main(TINY + ["algo=hiro", f"out={out}", "resume=true"]) == 0
  finally:
    jax.monitoring.unregister_event_listener(count)
  assert writes == []
  assert "resuming" in capsys.readouterr().out
  with open(out / "metrics.csv") as f:
    new = list(csv.DictReader(f))
  with open(tiny_run / "metrics.csv") as f:
    ref = list(csv.DictReader(f))
  assert [r["return"] for r in new if r["step"] == "800"] == ["12345.0"] * 6
  # the resumed run's clock goes on from the kept rows; everything else is as uninterrupted
  kept = max(float(r["seconds"]) for r in new if r["step"] == "800")
  assert all(float(r["seconds"]) > kept for r in new if r["step"] == "1600")
  no_clock = lambda rows: [{k: v for k, v in r.items() if k not in CLOCK_COLUMNS}
                           for r in rows if r["step"] == "1600"]
  assert no_clock(new) == no_clock(ref)
  # machine.json: the fresh run's start and the resumption's, from checkpoint 1's 800 steps
  assert [m["from_step"] for m in json.loads((out / "machine.json").read_text())] == [0, 800]
  # a different config may not resume here, and a fresh run may not overwrite it
  assert run.main(TINY + ["algo=hiro", f"out={out}", "resume=true", "seed=1"]) == 2
  assert run.main(TINY + ["algo=hiro", f"out={out}"]) == 2
  assert "already holds a run" in capsys.readouterr().err


def test_compare_and_render_on_the_tiny_run(tiny_run, tmp_path, capsys):
  assert compare.main([str(tiny_run), str(tiny_run), "--out", str(tmp_path / "cmp")]) == 0
  table = capsys.readouterr().out
  assert "hiro" in table and "16,16" in table
  assert "against hiro" in table and "+0.00" in table  # a run against itself: no difference
  first = min(r["step"] for r in run_folder.read_rows(str(tiny_run / "metrics.csv")))
  assert compare.main([str(tiny_run), "--out", str(tmp_path / "cmp1"), "--at-step",
                       str(first)]) == 0
  line = [l for l in capsys.readouterr().out.splitlines() if "16,16" in l][0]
  assert f" {first} " in line
  assert compare.main([str(tiny_run), "--at-step", "7"]) == 2
  assert (tmp_path / "cmp" / "learning_curves.png").exists()
  assert (tmp_path / "cmp" / "best_final.png").exists()
  assert render.main([str(tiny_run), "--every", "10", "--size", "64"]) == 0
  _check_gif(tiny_run / "policy_16_0.gif", frames=-(-100 // 10), size=64)
  assert compare.main([str(tmp_path)]) == 2


def _check_gif(path, frames, size, frame_ms=1000):
  """The gif plays `frames` frames of `frame_ms` each (the writer merges identical consecutive
  frames, adding their durations) at size x size, with the eval goals drawn red in each."""
  import imageio.v3 as iio
  from PIL import Image
  with Image.open(path) as im:
    ms = []
    for i in range(im.n_frames):
      im.seek(i)
      ms.append(im.info["duration"])
  assert sum(ms) == frames * frame_ms and all(m % frame_ms == 0 for m in ms), ms
  video = iio.imread(path)[..., :3].astype(int)
  assert video.shape == (len(ms), size, size, 3), video.shape
  r, g, b = video[..., 0], video[..., 1], video[..., 2]
  red = (r > 150) & (g < 90) & (b < 90)
  assert red.any(axis=(1, 2)).all()


def _without_compile(args):
  return [a for a in args if not a.startswith("compile=")]


def test_a_run_resumes_with_either_compile(tiny_run):
  """compile and tune_malloc change how the programs are compiled and where freed memory goes,
  not what they compute: resume=true accepts either (and still rejects a changed setting)."""
  args = _without_compile(TINY) + ["algo=hiro", f"out={tiny_run}", "resume=true"]
  assert run._same_config(tiny_run / "config.yaml", run.compose(args + ["compile=optimized"]))
  assert run._same_config(tiny_run / "config.yaml", run.compose(args + ["tune_malloc=false"]))
  other = [a.replace("seeds=2", "seeds=3") for a in args]
  assert not run._same_config(tiny_run / "config.yaml", run.compose(other + ["compile=quick"]))


def test_a_run_written_before_a_key_existed_resumes_with_its_old_value(tiny_run, tmp_path):
  """A config.yaml without train.student_init (runs before it existed) compares equal to the
  key's old behaviour, "fresh", and not to "teacher"."""
  from omegaconf import OmegaConf
  old = OmegaConf.load(tiny_run / "config.yaml")
  assert old.train.student_init == "fresh"
  del old.train["student_init"]
  OmegaConf.save(old, tmp_path / "config.yaml")
  args = TINY + ["algo=hiro", f"out={tiny_run}", "resume=true"]
  assert run._same_config(tmp_path / "config.yaml", run.compose(args))
  assert not run._same_config(tmp_path / "config.yaml",
                              run.compose(args + ["train.student_init=teacher"]))


def test_resume_with_a_larger_budget_extends_the_run(tiny_run, tmp_path, capsys):
  """A finished 1-block run resumed with steps=1600 ends with the 2-block tiny run's metrics
  and summary (but for the clock) and writes the new budget into its config.yaml; a budget
  below its checkpoint is refused, naming both."""
  from omegaconf import OmegaConf
  out = tmp_path / "short"
  short = [a.replace("steps=1600", "steps=800") for a in TINY] + ["algo=hiro", f"out={out}"]
  assert run.main(short) == 0
  assert run.latest_checkpoint(str(out / "checkpoints")) == 1
  assert OmegaConf.load(out / "config.yaml").steps == 800
  assert run.main(TINY + ["algo=hiro", f"out={out}", "resume=true"]) == 0
  assert _without_clock(out / "metrics.csv") == _without_clock(tiny_run / "metrics.csv")
  drop_clock = lambda s: {k: v for k, v in s.items() if k != "first_success"}
  new, ref = (json.loads((d / "summary.json").read_text()) for d in (out, tiny_run))
  assert drop_clock(new) == drop_clock(ref)
  assert ({g: f["steps"] for g, f in new["first_success"].items()}
          == {g: f["steps"] for g, f in ref["first_success"].items()})
  assert OmegaConf.load(out / "config.yaml").steps == 1600
  assert run._same_config(out / "config.yaml", run.compose(TINY + ["algo=hiro"]))
  capsys.readouterr()
  assert run.main(short + ["resume=true"]) == 2
  err = capsys.readouterr().err
  assert "steps=800" in err and "1600" in err


def test_compile_picks_the_training_programs_compiler_options(monkeypatch):
  """compile=quick jits the seed-vmapped init and block with QUICK_COMPILE, compile=optimized
  with XLA's defaults; neither key compiles anything here."""
  import jax

  from hirl_jax.train import QUICK_COMPILE
  real, seen = jax.jit, []
  monkeypatch.setattr(jax, "jit", lambda f, **kw: seen.append(kw.get("compiler_options"))
                      or real(f, **kw))
  monkeypatch.setattr(run, "_PROGRAMS", {})
  for mode, want in (("quick", QUICK_COMPILE), ("optimized", None)):
    cfg = run.compose(_without_compile(TINY) + [f"compile={mode}"])
    seen.clear()
    run._programs(cfg, run.build(cfg)[1])
    assert seen == [want, want], mode


def test_tune_malloc_is_applied_unless_false(monkeypatch):
  from hirl_jax import runtime
  calls = []
  monkeypatch.setattr(runtime, "tune_malloc", lambda: calls.append(1) or True)
  run.apply_tune_malloc(run.compose(TINY))
  assert calls == [1]
  run.apply_tune_malloc(run.compose(TINY + ["tune_malloc=false"]))
  assert calls == [1]


@pytest.mark.parametrize("args, words", [
    (["env=nope"], ["env"]), (["algo=nope"], ["algo"]), (["train.foo=1"], ["train.foo"]),
    (["steps=0"], ["steps", "0"]), (["seeds=-2"], ["seeds", "-2"]),
    (["eval_every=801"], ["eval_every", "801"]), (["train.batch_size=5000",
                                                   "train.buffer_size=100"], ["batch_size"]),
    (["notkeyvalue"], ["notkeyvalue"]), (["train.c=abc"], ["train.c", "abc", "integer"]),
    (["hyper.lo.critic_lr=fast"], ["hyper.lo.critic_lr", "fast", "number"]),
    (["train.hidden_lo=[0]"], ["train.hidden_lo"]), (["resume=maybe"], ["resume"]),
    (["train.relabel=3"], ["train.relabel=3", "set by its name", "allowed: True"]),
    (["algo=hiro", "train.relabel=false"], ["train.relabel=False", "algo='hiro'",
                                            "algo='hiro_norelabel'"]),
    (["algo=hirl", "train.multi_policy=true"], ["train.multi_policy=True", "its name"]),
    (["algo=td3", "train.t_inti=5"], ["train.t_inti=5", "algo='td3'", "allowed", "batch_size"]),
    (["train.goal_space=xyz"], ["goal_space", "xyz"]),
    (["algo=hirl", "train.student_init=copy"], ["student_init", "copy", "fresh", "teacher"]),
    (["train.correction_random=-1"], ["correction_random", "-1", ">= 0"]),
    (["train.correction_fraction=0"], ["correction_fraction", "0", "(0, 1]"]),
    (["train.correction_fraction=1.5"], ["correction_fraction", "1.5", "(0, 1]"]),
    (["seeds=100000", "train.buffer_size=200000"], ["estimated memory", "GB available"]),
    (["resume=true"], ["resume", "no run"]), (["schedule=nope"], ["schedule", "nope", "fast"]),
    (["schedule=fast", "eval_every=1020"], ["eval_every", "1020", "40"]),
    (["compile=fast"], ["compile", "fast", "optimized, quick"]),
    (["tune_malloc=yes"], ["tune_malloc", "yes", "true or false"]),
    (["workers=0"], ["workers", "0"]),
    ([f"workers={len(os.sched_getaffinity(0)) + 1}"], ["workers", "core", "allowed: 1 to"]),
    (["seeds=2", "only_seed=2"], ["only_seed", "2", "0 to 1"]),
    (["seeds=2", "only_seed=yes"], ["only_seed", "yes"]),
    (["seeds=2", "only_seed=0", "workers=2"], ["only_seed", "workers=2", "workers=1"]),
    (["algo=brax_sac", "env=pointmaze", "workers=2"], ["workers", "brax_sac"]),
    (["keep_every=0"], ["keep_every=0", "positive integer", "null"]),
    (["keep_every=true"], ["keep_every=True", "positive integer"])])
def test_bad_input_is_one_line_exit_2(args, words, capsys, tmp_path):
  assert run.main(args + [f"out={tmp_path}/x"]) == 2
  err = capsys.readouterr().err.strip()
  assert len(err.splitlines()) == 1 and all(w in err for w in words), err
  assert not (tmp_path / "x").exists()  # nothing written before the input is known good


def test_schedules_compose_and_build_without_compiling():
  """schedule=paper is the base config unchanged; schedule=fast changes only what
  docs/schedules.md lists, overrides the env's training settings, and builds a valid trainer."""
  from omegaconf import OmegaConf
  for env in ("antmaze", "pointmaze"):
    plain = OmegaConf.to_container(run.compose([f"env={env}"]))
    assert OmegaConf.to_container(run.compose([f"env={env}", "schedule=paper"])) == plain
    fast = OmegaConf.to_container(run.compose([f"env={env}", "schedule=fast"]))
    changed = {k: v for k, v in fast["train"].items() if plain["train"][k] != v}
    assert fast["eval_episodes"] == 20 and fast["steps"] == plain["steps"]
    _, trainer, _, _ = run.build(run.compose([f"env={env}", "schedule=fast"]))
    cfg = trainer.cfg
    assert (cfg.goal_space, cfg.num_envs, cfg.segments_per_iter, cfg.update_ratio,
            cfg.hidden_lo, cfg.hidden_hi, trainer.algo.correction_random) == (
                "xy", 4, 1, 1.0, (128, 128), (128, 128), 4)
    assert set(changed) <= {"goal_space", "num_envs", "segments_per_iter", "update_ratio",
                            "hidden_lo", "hidden_hi", "correction_random"}
    # the paper's updates per env step, at both levels
    assert trainer.n_lo_updates == cfg.steps_per_iter
    assert trainer.n_hi_updates == cfg.steps_per_iter / cfg.c


def test_env_algo_settings_apply_to_their_pair_only():
  """env_algo/pointswitchback_hac.yaml gives HAC's high level a critic learning rate of 1e-4 on
  pointswitchback only (and, through pointswitchback_sparse_hac.yaml, on its sparse variant;
  pointhairpin_sparse_hac.yaml on the sparse hairpin):
  HAC elsewhere, and the other algorithms there, keep the base config's 1e-3, and a
  command-line value wins over the file. Every file in env_algo/ names a real
  (env, algo) pair, so none is silently never picked."""
  lr = lambda *a: run.build(run.compose(list(a)))[2].hi.critic_lr
  assert float(lr("env=pointswitchback", "algo=hac")) == pytest.approx(1e-4)
  assert float(lr("env=pointswitchback_sparse", "algo=hac")) == pytest.approx(1e-4)
  assert float(lr("env=pointhairpin_sparse", "algo=hac")) == pytest.approx(1e-4)
  assert float(lr("env=pointmaze", "algo=hac")) == pytest.approx(1e-3)
  assert float(lr("env=pointhairpin", "algo=hac")) == pytest.approx(1e-3)
  for env in ("pointswitchback", "pointswitchback_sparse", "pointhairpin_sparse"):
    for algo in ("hiro", "hirl", "td3"):
      assert float(run.compose([f"env={env}", f"algo={algo}"]).hyper.hi.critic_lr) == 1e-3
  assert float(lr("env=pointswitchback", "algo=hac", "hyper.hi.critic_lr=0.001")) == (
      pytest.approx(1e-3))
  configs = os.path.join(os.path.dirname(run.__file__), "configs")
  names = lambda group: {f[:-5] for f in os.listdir(os.path.join(configs, group))}
  pairs = {f"{e}_{a}" for e in names("env") for a in names("algo")}
  assert names("env_algo") and names("env_algo") <= pairs, names("env_algo") - pairs


@pytest.mark.parametrize("env", ["antmaze", "pointmaze", "pointswitchback", "pointswitchback_sparse",
                                 "pointhairpin", "pointhairpin_sparse", "pointzigzag", "pointzigzag_sparse"])
def test_hirl_phases_scale_with_the_budget(env):
  """hirl_norelabel's window holds one phase of high transitions (t_student / c) at each env's
  budget, and several whole phases fit the env's default budget."""
  _, trainer, _, _ = run.build(run.compose([f"env={env}", "algo=hirl_norelabel"]))
  a = trainer.algo
  assert a.recent_window == a.t_student // trainer.cfg.c
  assert trainer.n_phases >= 4


def test_run_uses_the_persistent_compilation_cache(monkeypatch, tmp_path):
  """run.py turns JAX's persistent compilation cache on by itself (what lets a resumed run skip
  compiling): in $JAX_COMPILATION_CACHE_DIR, else the repository's .jax_cache."""
  import jax
  before = jax.config.jax_compilation_cache_dir
  root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
  try:
    monkeypatch.delenv("JAX_COMPILATION_CACHE_DIR", raising=False)
    jax.config.update("jax_compilation_cache_dir", None)
    run.use_compilation_cache()
    assert jax.config.jax_compilation_cache_dir == os.path.join(root, ".jax_cache")
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "cache"))
    run.use_compilation_cache()  # nothing compiles before the finally below puts it back
    assert jax.config.jax_compilation_cache_dir == str(tmp_path / "cache")
  finally:
    jax.config.update("jax_compilation_cache_dir", before)


def test_unwritable_out_is_refused(tmp_path, capsys):
  locked = tmp_path / "locked"
  locked.mkdir()
  (locked / "file").write_text("not a folder")
  assert run.main(TINY + [f"out={locked}/file/run"]) == 2
  assert "cannot be written" in capsys.readouterr().err


KEYS = ["env", "algo", "seeds", "steps", "eval_every", "eval_episodes", "train.c",
        "train.num_envs", "train.batch_size", "hyper.alpha_pi", "hyper.lo.tau", "train.hidden_lo",
        "train.goal_space", "resume", "seed", "nope", "train.nope", "env_overrides.episode_length",
        "env_defaults"]
VALUES = ["true", "[1,2]", "[]", "1e-3", "null", "${x}", "antmaze", "hac", "-1", "0", "'a b'",
          "[", "{a: 1}", "1.5", "xy"]


def test_env_defaults_rebuild_the_physics_a_run_was_made_with(tmp_path):
  """`env_defaults`: 3 (today's) trains Maze at 0.01 s with envs/solver.py and closed-form wall
  contacts; 2 rebuilds MJX's solver and collision at 0.01 s; 1, or a config.yaml
  without the key (a run written before it existed), those at 0.02 s, an explicit override
  still winning; other envs are the same in all. Resuming such an old Maze run without
  env_defaults=1 is refused with that advice, before anything compiles."""
  from omegaconf import OmegaConf

  from hirl_jax.run_folder import build_from_config, env_overrides_of, read_config
  mjx_solver = {"solver": "mjx", "collision": "mjx", "iterations": 3}
  old_maze = {"timestep": 0.02, "solref_timeconst": 0.02, **mjx_solver}
  assert env_overrides_of({"env": "antmaze", "env_overrides": {}}) == old_maze
  assert env_overrides_of({"env": "antmaze", "env_defaults": 1}) == old_maze
  assert env_overrides_of({"env": "antmaze", "env_defaults": 2}) == mjx_solver
  assert env_overrides_of({"env": "antmaze", "env_defaults": 3, "env_overrides": {}}) == {}
  assert env_overrides_of({"env": "antmaze", "env_overrides": {"timestep": 0.01}}) == {
      **old_maze, "timestep": 0.01}
  for name in ("pointmaze", "antpush", "antfall"):
    for v in (2, 3):
      assert env_overrides_of({"env": name}) == env_overrides_of({"env": name, "env_defaults": v})
  for bad in (4, 0, True, 2.0, "2", None):
    with pytest.raises(ValueError, match=f"env_defaults={bad!r}: allowed: 1 \\(Maze at 0.02 s"):
      env_overrides_of({"env": "antmaze", "env_defaults": bad})
  for argv, dt, solver in (([], 0.01, "newton_exact"), (["env_defaults=2"], 0.01, "mjx"),
                           (["env_defaults=1"], 0.02, "mjx"),
                           (["env_defaults=1", "+env_overrides.timestep=0.01"], 0.01, "mjx")):
    env, _, _, _ = run.build(run.compose(["env=antmaze", "schedule=fast", *argv]))
    assert env.mj_model.opt.timestep == pytest.approx(dt), argv
    assert env.config.physics.solver == solver, argv
    assert env.config.physics.collision == ("closed_form" if solver != "mjx" else "mjx"), argv
    assert env.mj_model.opt.iterations == (16 if solver != "mjx" else 3), argv
  with pytest.raises(run.UsageError, match=r"env_defaults=0: allowed: 1 \(Maze at 0.02 s"):
    run.build(run.compose(["env=antmaze", "env_defaults=0"]))
  # an old run's folder: its config.yaml as written before the key existed
  cfg = run.compose(["env=antmaze", "schedule=fast", f"out={tmp_path}", "resume=true"])
  was = run._config_dict(cfg)
  assert was.pop("env_defaults") == 3
  (tmp_path / "config.yaml").write_text(OmegaConf.to_yaml(was))
  assert build_from_config(read_config(str(tmp_path)))[0].mj_model.opt.timestep == 0.02
  with pytest.raises(run.UsageError, match=r"made with env_defaults=1 \(allowed: .*\); pass "
                                           r"env_defaults=1 to resume it"):
    run.prepare_out(cfg)
  old = run.compose(["env=antmaze", "schedule=fast", f"out={tmp_path}", "resume=true",
                     "env_defaults=1"])
  with pytest.raises(run.UsageError, match="holds no complete checkpoint"):  # the config matched
    run.prepare_out(old)
  other = run.compose(["env=antmaze", "schedule=fast", f"out={tmp_path}", "resume=true",
                       "env_defaults=1", "seed=3"])
  with pytest.raises(run.UsageError, match="was made with a different config"):
    run.prepare_out(other)


def test_parser_never_crashes():
  """Property: whatever the arguments, parsing and validation either succeed or raise the
  one-line UsageError; never another exception (which would print a traceback)."""
  from hypothesis import given, settings, strategies as st

  value = st.one_of(st.integers(-10, 5000).map(str), st.sampled_from(VALUES),
                    st.text(max_size=5))
  arg = st.one_of(st.tuples(st.sampled_from(KEYS), value).map("=".join), st.text(max_size=8))

  @settings(max_examples=40, deadline=None)
  @given(st.lists(arg, max_size=4))
  def check(argv):
    try:
      run.build(run.compose(argv))
    except run.UsageError as e:
      assert "\n" not in str(e)

  check()


def test_other_seed_differs(tiny_run, tmp_path):
  """`seed=` changes the numbers of every row (the header stays). That the same seed
  gives the same metrics.csv to the byte, in another process, is the SIGKILL test's comparison
  below: its interrupted and resumed run must equal the tiny run in every column but `seconds`
  and `steal`."""
  assert run.main(TINY + ["algo=hiro", "seed=1", f"out={tmp_path / 'other'}"]) == 0
  other = _without_clock(tmp_path / "other" / "metrics.csv")
  ref = _without_clock(tiny_run / "metrics.csv")
  assert other[0] == ref[0] and len(other) == len(ref)
  assert all(a != b for a, b in zip(other[1:], ref[1:]))  # every (step, seed, goal) row


def test_resume_refuses_a_folder_without_a_complete_checkpoint(tiny_run, tmp_path, capsys):
  out = tmp_path / "broken"
  out.mkdir()
  shutil.copy(tiny_run / "config.yaml", out / "config.yaml")
  (out / "checkpoints").mkdir()
  (out / "checkpoints" / "junk.txt").write_text("not a checkpoint")
  # a save cut short: orbax's temporary folder, never renamed to its step
  (out / "checkpoints" / "3.orbax-checkpoint-tmp-1").mkdir()
  assert run.main(TINY + ["algo=hiro", f"out={out}", "resume=true"]) == 2
  assert "no complete checkpoint" in capsys.readouterr().err


def test_sigkill_then_resume_gives_the_uninterrupted_metrics(tiny_run, tmp_path):
  """A real run.py process of the tiny run, killed with SIGKILL while it is still running, at a
  random point after its first checkpoint, then resumed, ends with the uninterrupted tiny run's
  metrics.csv, every column but the wall-clock `seconds` and `steal` to the byte; `seconds`
  goes on increasing across the cut."""
  import random
  import signal
  import subprocess
  import time

  args = TINY + ["algo=hiro"]  # 2 evaluations, a checkpoint after each
  root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
  script = os.path.join(root, "tests", "doubles.py")  # run.py's command line, on the double
  env = {**os.environ, "PYTHONPATH": root}
  cut = tmp_path / "cut"
  p = subprocess.Popen([sys.executable, script, *args, f"out={cut}"], env=env,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
  deadline = time.time() + 600
  while run.latest_checkpoint(str(cut / "checkpoints")) is None and p.poll() is None:
    assert time.time() < deadline
    time.sleep(0.05)
  time.sleep(random.Random(0).uniform(0.0, 1.0))
  assert p.poll() is None, "the run ended before the kill: nothing was interrupted"
  p.send_signal(signal.SIGKILL)
  assert p.wait() == -signal.SIGKILL
  r = subprocess.run([sys.executable, script, *args, f"out={cut}", "resume=true"], env=env,
                     capture_output=True, text=True, timeout=600)
  assert r.returncode == 0, r.stderr[-2000:]
  assert _without_clock(cut / "metrics.csv") == _without_clock(tiny_run / "metrics.csv")
  secs = [float(r["seconds"]) for r in csv.DictReader(open(cut / "metrics.csv"))]
  assert secs == sorted(secs) and secs[-1] > secs[0]


def test_nonfinite_params_stop_the_run_and_keep_the_last_good_checkpoint(tmp_path, capsys):
  """An infinite learning rate makes the params non-finite in the first block with updates
  (block 2: block 1 is all warm-up). The run stops there with a message naming the seed and
  the step, exit code 3; checkpoint 1 stays, and no checkpoint of the bad block is written
  (without the stop, the run's last block would write checkpoint 2). The tiny run's config but
  for the learning rate, a traced argument: the same programs."""
  out = tmp_path / "nan"
  args = TINY + ["algo=hiro", "hyper.lo.critic_lr=inf", f"out={out}"]
  assert run.main(args) == 3
  err = capsys.readouterr().err
  assert "seed 0" in err and "1600" in err and "last good checkpoint is step 800" in err
  assert sorted(os.listdir(out / "checkpoints")) == ["1", "digest-1.json"]
  with open(out / "metrics.csv") as f:
    rows = list(csv.DictReader(f))
  assert {r["step"] for r in rows} == {"800", "1600"}  # the bad block's numbers are kept
  assert all(float(r["nonfinite_params"]) > 0 for r in rows if r["step"] == "1600")


def test_load_policy_acts_as_the_trainer_and_its_episodes_are_the_trainers_evaluation(tiny_run):
  """hirl_jax.load_policy on the tiny run's last checkpoint: its actions are the trainer's own
  acting path (`subgoal`, `low_action`, the goal transition) on the restored state, and its
  episodes, one env step at a time from the evaluation's starts, are the trainer's evaluation
  of that state under the same key, episode by episode (success and final distance)."""
  import jax
  import jax.numpy as jnp

  from hirl_jax import hiro, load_policy
  policy = load_policy(str(tiny_run), seed=1)
  env, tr, st = policy.env, policy.trainer, policy.state
  assert policy.checkpoint == 2 and tr.cfg.hierarchical and isinstance(env, FreePointMaze)
  # the restored parameters are the checkpoint's, not a fresh init
  fresh = jax.jit(tr.init)(jax.random.PRNGKey(0), st.hyper)
  assert not np.allclose(jax.tree.leaves(fresh.lo.actor)[0], jax.tree.leaves(st.lo.actor)[0])
  k1, k2 = jax.random.split(jax.random.PRNGKey(5))
  obs = jax.random.normal(k1, (2, env.observation_size)) * 3
  goal = env.eval_goals[:2]
  a0, c1 = policy.act(policy.init(), obs[0], goal[0])
  es = env.reset_lazy(k2, goal[0]).replace(obs=obs[0])
  g_want = tr.subgoal(st, jax.tree.map(lambda x: x[None], es), None, False, False)[0][0]
  np.testing.assert_allclose(c1.subgoal, g_want, rtol=1e-5, atol=1e-5)
  np.testing.assert_allclose(a0, tr.low_action(st, obs[:1], g_want[None], None, False,
                                                 False)[0], rtol=1e-5, atol=1e-5)
  a1, c2 = policy.act(c1, obs[1], goal[0])  # within the segment: the goal transition
  g1 = hiro.goal_transition(obs[0], g_want, obs[1], tr.dims)
  np.testing.assert_allclose(c2.subgoal, g1, rtol=1e-5, atol=1e-5)
  np.testing.assert_allclose(a1, tr.low_action(st, obs[1:], g1[None], None, False, False)[0],
                             rtol=1e-5, atol=1e-5)
  c = policy.init().replace(t=jnp.int32(tr.cfg.c))  # a new segment: a new subgoal
  np.testing.assert_allclose(policy.act(c, obs[1], goal[0])[1].subgoal, tr.subgoal(
      st, jax.tree.map(lambda x: x[None], es.replace(obs=obs[1])), None, False, False)[0][0],
      rtol=1e-5, atol=1e-5)
  # whole episodes from the evaluation's starts: the evaluation's own, episode by episode
  key, n_ep = jax.random.PRNGKey(11), 2
  want, _, _, _ = jax.jit(lambda st, k: tr.eval_rollout(st, k, n_ep))(st, key)
  goals = jnp.repeat(env.eval_goals, n_ep, 0)
  starts = jax.jit(jax.vmap(tr._reset))(jax.random.split(key, len(goals)), goals)
  step = jax.jit(env.step)
  for e in range(len(goals)):
    s, carry = jax.tree.map(lambda x: x[e], starts), policy.init()
    for _ in range(env.config.episode_length):
      action, carry = policy.act(carry, s.obs, s.info["goal"])
      s = step(s, action)
    assert bool(s.info["success"]) == bool(want.info["success"][e])
    np.testing.assert_allclose(s.info["distance"], want.info["distance"][e], rtol=1e-4,
                               atol=1e-4)
  assert len(set(np.round(np.asarray(want.info["distance"]), 3))) > 1  # episodes differ
  with pytest.raises(ValueError, match="seed=5"):
    load_policy(str(tiny_run), seed=5)


def test_readme_load_policy_example_runs(tiny_run, capsys):
  import re
  readme = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "README.md")
  section = open(readme).read().split("## A trained policy in your own code", 1)[1]
  code = re.findall(r"```python\n(.*?)```", section, re.S)[0]
  assert '"runs/pointmaze-hiro"' in code
  scope = {}
  exec(compile(code.replace('"runs/pointmaze-hiro"', repr(str(tiny_run))), "README.md", "exec"),
       scope)
  distance, success = capsys.readouterr().out.split()
  assert float(distance) == pytest.approx(float(scope["state"].info["distance"]))
  assert scope["policy"].trainer.cfg.hierarchical and scope["carry"].t == 100


def _workers_on_the_double(monkeypatch):
  """run.py's seed processes on the test double, as the tests' own runs are."""
  root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
  monkeypatch.setattr(run, "SEED_PROCESS", [sys.executable, os.path.join(root, "tests",
                                                                          "doubles.py")])
  monkeypatch.setenv("PYTHONPATH", root)
  monkeypatch.setattr(run, "POLL_S", 0.2)


def test_only_seed_takes_its_key_from_the_whole_runs_split():
  import jax
  cfg = run.compose(TINY + ["seeds=3", "seed=5"])
  keys = run.seed_keys(cfg)
  assert keys.shape[0] == 3 and run.seeds_here(cfg) == 3
  for i in range(3):
    one = run.compose(TINY + ["seeds=3", "seed=5", f"only_seed={i}"])
    assert run.seeds_here(one) == 1
    np.testing.assert_array_equal(jax.random.key_data(run.seed_keys(one))[0],
                                  jax.random.key_data(keys)[i])


@pytest.fixture(scope="module")
def workers_run(tmp_path_factory):
  mp = pytest.MonkeyPatch()
  _workers_on_the_double(mp)
  out = tmp_path_factory.mktemp("workers") / "hiro"
  try:
    assert run.main(TINY + ["algo=hiro", "workers=2", f"out={out}"]) == 0
  finally:
    mp.undo()
  return out


def test_workers_run_each_seed_as_its_own_run_with_the_vmapped_streams(workers_run, tiny_run):
  """workers=2: seed i is out/seed-i, a 1-seed run with only_seed=i, and out's metrics.csv is
  theirs with the seeds renumbered; each seed follows the vmapped run's seed i (same key), so
  its evaluations match the tiny run's to float rounding, and the two seeds differ."""
  from omegaconf import OmegaConf
  merged = run_folder.read_rows(str(workers_run / "metrics.csv"))
  assert sorted({r["seed"] for r in merged}) == [0, 1]
  vmapped = run_folder.read_rows(str(tiny_run / "metrics.csv"))
  for s in (0, 1):
    c = OmegaConf.load(workers_run / f"seed-{s}" / "config.yaml")
    assert (c.only_seed, c.workers, c.seeds) == (s, 1, 2)
    own = run_folder.read_rows(str(workers_run / f"seed-{s}" / "metrics.csv"))
    assert {r["seed"] for r in own} == {0}
    assert [{**r, "seed": s} for r in own] == [r for r in merged if r["seed"] == s]
    ref = [r for r in vmapped if r["seed"] == s]
    assert [(r["step"], r["goal"]) for r in own] == [(r["step"], r["goal"]) for r in ref]
    np.testing.assert_allclose([r["final_distance"] for r in own],
                               [r["final_distance"] for r in ref], rtol=1e-3)
  d = {s: [r["final_distance"] for r in merged if r["seed"] == s] for s in (0, 1)}
  assert d[0] != d[1]
  summary = json.loads((workers_run / "summary.json").read_text())
  assert summary["seeds"] == 2
  assert OmegaConf.load(workers_run / "config.yaml").workers == 2


def test_load_policy_and_render_read_a_workers_run(workers_run):
  """load_policy(out, seed=i) of a workers run is seed i's own folder's policy (its only seed),
  and load_state names the seed folders instead of failing on the missing checkpoints."""
  import jax
  import numpy as np

  from hirl_jax import load_policy, run_folder
  for i in (0, 1):
    p = load_policy(str(workers_run), seed=i)
    _, _, state, step = run_folder.load_state(str(workers_run / f"seed-{i}"))
    assert p.seed == i and p.checkpoint == step and jax.tree.leaves(state)[0].shape[0] == 1
    for a, b in zip(jax.tree.leaves(p.state), jax.tree.leaves(state)):
      np.testing.assert_array_equal(a, b[0])
    goal = p.env.eval_goals[0]
    obs = p.trainer._reset(jax.random.PRNGKey(0), goal).obs
    action, _ = p.act(p.init(), obs, goal)
    assert np.isfinite(np.asarray(action)).all()
  a0, a1 = (jax.tree.leaves(load_policy(str(workers_run), seed=i).state.lo.actor)[0]
            for i in (0, 1))
  assert not np.array_equal(a0, a1)  # two seeds, two policies
  with pytest.raises(ValueError, match="seeds 0..1"):
    load_policy(str(workers_run), seed=2)
  with pytest.raises(ValueError, match="seed-<i>"):
    run_folder.load_state(str(workers_run))
  assert render.main([str(workers_run), "--seed", "1", "--every", "10", "--size", "64"]) == 0
  _check_gif(workers_run / "policy_16_0.gif", frames=-(-100 // 10), size=64)


def test_high_critic_probe_on_the_tiny_run(tiny_run, capsys):
  """experiments/high_critic.py: the high level's subgoal and Q at each eval goal's start are
  the restored networks' own, and the grid's range holds a grid corner's Q."""
  import jax
  import jax.numpy as jnp
  import numpy as np

  from experiments import high_critic
  from hirl_jax import load_policy
  rows = high_critic.probe(str(tiny_run), 0, grid=3)
  p = load_policy(str(tiny_run), 0)
  nets = p.trainer.hi_nets
  assert [r["goal"] for r in rows] == np.asarray(p.env.eval_goals).tolist()
  for r, goal in zip(rows, p.env.eval_goals):
    flat = jnp.concatenate([p.trainer._reset(jax.random.PRNGKey(0), goal).obs, goal])[None]
    a = nets.act(p.state.hi.actor, flat)
    q1, q2 = nets.q(p.state.hi.critic, flat, a)
    np.testing.assert_allclose(r["subgoal"], np.asarray(a[0]), rtol=1e-6)
    np.testing.assert_allclose([r["q1"], r["q2"]], [float(q1[0]), float(q2[0])], rtol=1e-5)
    corner = np.asarray(a).copy()
    corner[0, :2] = -np.asarray(nets.high)[:2]
    qc = float(nets.q1(p.state.hi.critic, flat, jnp.asarray(corner))[0])
    assert r["grid_min"] - 1e-5 <= qc <= r["grid_max"] + 1e-5
  assert high_critic.main([str(tiny_run), "--grid", "3"]) == 0
  assert len(capsys.readouterr().out.splitlines()) == len(rows)
  assert high_critic.main([str(tiny_run), "--grid", "1"]) == 2
  assert "--grid 1" in capsys.readouterr().err


def test_workers_resume_keeps_finished_seeds_and_resumes_the_others(workers_run, tmp_path,
                                                                     monkeypatch, capsys):
  """A workers run whose seed 1 stopped after its first checkpoint: resume=true leaves seed 0
  alone, resumes seed 1 from its checkpoint, and ends with the uninterrupted metrics."""
  out = tmp_path / "cut"
  shutil.copytree(workers_run, out)
  assert run.main(TINY + ["algo=hiro", "workers=2", f"out={out}"]) == 2  # never overwritten
  assert "already holds a run" in capsys.readouterr().err
  shutil.rmtree(out / "seed-1" / "checkpoints" / "2")
  seed0_log = (out / "seed-0" / "run.log").read_text()
  _workers_on_the_double(monkeypatch)
  assert run.main(TINY + ["algo=hiro", "workers=2", f"out={out}", "resume=true"]) == 0
  assert "seeds [0] finished, 1 to run" in capsys.readouterr().out
  assert (out / "seed-0" / "run.log").read_text() == seed0_log
  assert "resuming" in (out / "seed-1" / "run.log").read_text()
  assert _without_clock(out / "metrics.csv") == _without_clock(workers_run / "metrics.csv")


def test_each_seed_process_is_pinned_to_its_own_core_with_single_threaded_eigen(monkeypatch):
  """The seed processes, as started by main_workers (here a stand-in that reports its CPU
  affinity and XLA_FLAGS instead of training): one core each, different cores, XLA's
  single-threaded Eigen; the parent's own affinity unchanged afterwards."""
  if len(os.sched_getaffinity(0)) < 2:
    pytest.fail("needs 2 CPU cores (the workers' point)")
  report = ("import os, sys, json; out = [a.split('=', 1)[1] for a in sys.argv "
            "if a.startswith('out=')][0]; os.makedirs(out + '/checkpoints/2', exist_ok=True); "
            "open(out + '/pinned.json', 'w').write(json.dumps([sorted(os.sched_getaffinity(0)), "
            "os.environ.get('XLA_FLAGS', '')]))")
  monkeypatch.setattr(run, "SEED_PROCESS", [sys.executable, "-c", report])
  monkeypatch.setattr(run, "POLL_S", 0.1)
  monkeypatch.setattr(run, "_merge_seeds", lambda *a: {"final_success": {}})
  monkeypatch.setattr(run, "_print_summary", lambda *a, **k: None)
  import tempfile
  before = os.sched_getaffinity(0)
  with tempfile.TemporaryDirectory() as tmp:
    out = os.path.join(tmp, "w")
    os.makedirs(out)
    cfg = run.compose(TINY + ["algo=hiro", "workers=2", f"out={out}"])
    assert run.main_workers(cfg, TINY + ["workers=2"], out, 2, []) == 0
    seen = [json.load(open(os.path.join(out, f"seed-{s}", "pinned.json"))) for s in (0, 1)]
  assert os.sched_getaffinity(0) == before
  (c0, f0), (c1, f1) = seen
  assert len(c0) == len(c1) == 1 and c0 != c1, seen
  assert run.SINGLE_THREAD in f0.split() and run.SINGLE_THREAD in f1.split()


def test_killing_a_workers_run_stops_its_seed_processes(tmp_path):
  """SIGTERM to the workers' parent (`kill PID`) ends the seed processes it started too."""
  import signal
  import subprocess
  import time
  root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
  out = tmp_path / "w"
  out.mkdir()
  child = ("import os, sys, time; out = [a.split('=', 1)[1] for a in sys.argv "
           "if a.startswith('out=')][0]; open(out + '/pid', 'w').write(str(os.getpid())); "
           "time.sleep(600)")
  parent = (f"import sys; from experiments import run; run.SEED_PROCESS = [sys.executable, '-c', {child!r}]; "
            f"args = {TINY!r} + ['algo=hiro', 'workers=2', 'out={out}']; "
            f"sys.exit(run.main_workers(run.compose(args), args, {str(out)!r}, 2, []))")
  p = subprocess.Popen([sys.executable, "-c", parent], cwd=root)
  pids = [out / f"seed-{s}" / "pid" for s in (0, 1)]
  deadline = time.time() + 300
  while not all(f.exists() and f.read_text() for f in pids):
    assert time.time() < deadline and p.poll() is None
    time.sleep(0.1)
  p.send_signal(signal.SIGTERM)
  assert p.wait(timeout=60) == 128 + signal.SIGTERM
  for f in pids:
    pid = int(f.read_text())
    for _ in range(100):  # the parent waited for it: gone, or at most a zombie being reaped
      try:
        os.kill(pid, 0)
      except ProcessLookupError:
        break
      time.sleep(0.1)
    else:
      pytest.fail(f"seed process {pid} outlived its parent")



def test_resume_refuses_a_budget_that_changes_hirls_phases(tmp_path, capsys):
  """HiRL's phase count, and so each merge's beta, follows from the budget: resume=true refuses a
  `steps` with another count, naming both counts and the steps allowed, before any checkpoint is
  read; one with the same count passes that check (and then wants a checkpoint), as does any
  `steps` for HIRO."""
  out = tmp_path / "run"
  out.mkdir()

  def args(algo, steps):  # phases: (budget - 400) // 800, one at 1200-1600, two at 2000
    return ([a.replace("steps=1600", f"steps={steps}").replace("eval_every=800", "eval_every=400")
             for a in TINY]
            + [f"algo={algo}", "train.t_init=400", "train.t_student=800", f"out={out}"])

  (out / "config.yaml").write_text(run._config_text(run.compose(args("hirl", 1200))))
  capsys.readouterr()
  assert run.main(args("hirl", 2000) + ["resume=true"]) == 2
  err = capsys.readouterr().err
  for words in ("steps=2000", "2 student phases", "the 1 that steps=1200", "1200 to 1600"):
    assert words in err, (words, err)
  assert run.main(args("hirl", 1600) + ["resume=true"]) == 2
  err = capsys.readouterr().err
  assert "phases" not in err and "no complete checkpoint" in err, err
  (out / "config.yaml").write_text(run._config_text(run.compose(args("hiro", 1200))))
  assert run.main(args("hiro", 2000) + ["resume=true"]) == 2
  err = capsys.readouterr().err
  assert "phases" not in err and "no complete checkpoint" in err, err


def test_merge_probe_evaluates_the_high_level_merged_with_its_student(tiny_run, tmp_path,
                                                                      capsys):
  """experiments/merge_probe.py: each beta's evaluation is Trainer.evaluate of the state whose
  high-level actor is beta theta_s + (1 - beta) theta_h (beta 0: the high level, 1: the
  student), over the same keys for every beta; main reads a HiRL checkpoint, names the phase,
  and refuses runs without a student and bad values."""
  import jax

  from experiments import merge_probe
  args = TINY + ["algo=hirl", "train.t_init=400", "train.t_student=800"]  # one phase, 400-1200
  cfg = run.compose(args)
  _, trainer, hyper, _ = run.build(cfg)
  keys = jax.random.split(jax.random.PRNGKey(3), 2)
  state = jax.vmap(trainer.init, in_axes=(0, None))(keys, hyper)
  state = state.replace(steps=state.steps + 600)  # 200 steps into the phase
  st = jax.tree.map(lambda x: x[1], state)
  key = jax.random.PRNGKey(7)
  got = merge_probe.merged_evaluations(trainer, st, [0.0, 0.25, 1.0], key, repeats=2)
  ev = jax.jit(trainer.evaluate)
  for beta in (0.0, 0.25, 1.0):
    actor = jax.tree.map(lambda h, s: beta * s + (1 - beta) * h, st.hi.actor, st.student.actor)
    m = st.replace(hi=st.hi.replace(actor=actor))
    want = [ev(m, k) for k in jax.random.split(key, 2)]
    for name in ("success", "return", "final_distance"):
      np.testing.assert_allclose(got[beta][name], np.mean([w[name] for w in want], 0),
                                 rtol=1e-5, atol=1e-5)
  # the two networks act differently, so the betas' evaluations can tell them apart
  assert not np.allclose(got[0.0]["return"], got[1.0]["return"])
  out = tmp_path / "hirl"
  out.mkdir()
  (out / "config.yaml").write_text(run._config_text(cfg))
  with run_folder.Checkpoints(str(out)) as checkpoints:
    checkpoints.save(1, state)
  capsys.readouterr()
  assert merge_probe.main([str(out), "--seed", "1", "--beta", "0,0.25,1", "--repeats", "2",
                           "--key", "7"]) == 0
  lines = capsys.readouterr().out.splitlines()
  assert lines[0] == ("hirl hirl, seed 1, checkpoint 1 at 600 env steps: phase 1 of 1, 200 of "
                      "its 800 steps done; its merge at 1200 uses beta 0.5")
  assert lines[1].startswith(f"{cfg.eval_episodes} episodes per goal x 2")
  rows = [l.split() for l in lines[3:]]
  assert [r[0] for r in rows] == ["0", "0.25", "1"]
  for r, beta in zip(rows, (0.0, 0.25, 1.0)):
    assert [float(x) for x in r[1:-1]] == pytest.approx(got[beta]["success"], abs=0.006)
    assert float(r[-1]) == pytest.approx(float(got[beta]["final_distance"].mean()), abs=0.006)
  for argv, words in (([str(tiny_run)], "algo=hiro has no student"),
                      ([str(out), "--beta", "0,1.5"], "--beta 0,1.5: must be"),
                      ([str(out), "--seed", "2"], "--seed 2: the run has seeds 0 to 1"),
                      ([str(out), "--repeats", "0"], "--repeats 0: must be a positive")):
    assert merge_probe.main(argv) == 2
    assert words in capsys.readouterr().err


def test_endings_sorts_the_evaluation_episodes(tiny_run, capsys):
  """experiments/endings.py: its episodes are the run's own evaluation (Trainer.evaluate's
  success and any-step success under the same key and episode count), each sorted into one
  kind; the torso's up component and the kinds on known cases; main refuses bad values."""
  import jax

  from experiments import endings
  from hirl_jax.run_folder import load_state
  env, trainer, state, ck = load_state(str(tiny_run))
  n_ep = trainer.cfg.eval_episodes
  for seed in (0, 1):
    got = endings.endings(str(tiny_run), seed=seed, episodes=n_ep, key=5)
    assert got["checkpoint"] == ck
    want = jax.jit(trainer.evaluate)(jax.tree.map(lambda x: x[seed], state),
                                     jax.random.PRNGKey(5))
    for i, name in enumerate(env.eval_goal_names):
      r = got[name]
      assert r["kind"].shape == (n_ep,) and r["final_xy"].shape == (n_ep, 2)
      assert np.mean(r["kind"] == 0) == pytest.approx(float(want["success"][i]))
      assert np.mean(r["kind"] <= 1) == pytest.approx(float(want["any_success"][i]))
      assert np.mean(r["final_distance"]) == pytest.approx(float(want["final_distance"][i]),
                                                           rel=1e-5)
      assert not (r["kind"] == 2).any()  # the point mass has no torso to land on
      np.testing.assert_array_equal(r["first"] > 0, r["kind"] <= 1)
    # each segment's subgoal as the high level proposed it: the first, from the start states
    st = jax.tree.map(lambda x: x[seed], state)
    goals = np.repeat(np.asarray(env.eval_goals), n_ep, 0)
    starts = jax.vmap(trainer._reset)(jax.random.split(jax.random.PRNGKey(5), len(goals)), goals)
    first = np.asarray(trainer.subgoal(st, starts, None, False, False)[0])
    for i, name in enumerate(env.eval_goal_names):
      sl = slice(i * n_ep, (i + 1) * n_ep)
      g = got[name]["subgoals"]
      assert g.shape == (env.config.episode_length // trainer.cfg.c, n_ep, first.shape[1])
      np.testing.assert_allclose(g[0], first[sl], atol=1e-6)
      np.testing.assert_allclose(got[name]["proposed_at"][0], starts.data.qpos[sl, :2])
      assert got[name]["block"].shape == (n_ep, 0)
  lines = endings.subgoal_lines(np.array([[[3.0, 4.0]], [[0.0, 10.0]], [[6.0, 8.0]]]),
                                np.array([[[1.0, 1.0]], [[2.0, 2.0]], [[0.0, 0.0]]]),
                                np.array([10.0, 10.0]))
  assert lines == ["  subgoals       |(x, y)| 10.0 (median) of limit 14.1; 17% of components at "
                   "a limit", "  ant + subgoal  first segment (  4.0,   5.0), middle segment "
                   "(  2.0,  12.0), last segment (  6.0,   8.0) (mean)"]
  assert endings.block_line(np.array([[0.5, -2.0], [0.2, 0.0]]), "yz") == (
      "  block          moved more than 1 in 1 of 2 episodes; final slide (mean) y +0.35, "
      "z -1.00")
  # upright, on its back, on its side; rotations about x by 0, pi and pi/2
  np.testing.assert_allclose(endings.torso_up([[1, 0, 0, 0], [0, 1, 0, 0],
                                               [np.cos(np.pi / 4), np.sin(np.pi / 4), 0, 0]]),
                             [1, -1, 0], atol=1e-12)
  dist = np.array([[9.0, 4.0, 9.0, 9.0, 9.0],   # env step 1
                   [3.0, 8.0, 9.0, 9.0, 9.0]])  # env step 2 (the last)
  kinds = endings.classify(dist[-1] < 5, dist, np.array([1.0, -1.0, -0.5, 0.9, -1.0]), 5.0)
  np.testing.assert_array_equal(kinds, [0, 1, 2, 3, 2])
  np.testing.assert_array_equal(endings.classify(dist[-1] < 5, dist, None, 5.0), [0, 1, 3, 3, 3])
  capsys.readouterr()
  assert endings.main([str(tiny_run), "--seed", "1", "--episodes", str(n_ep), "--key", "5"]) == 0
  text = capsys.readouterr().out
  r = endings.endings(str(tiny_run), seed=1, episodes=n_ep, key=5)["16,0"]
  assert f"goal (16,0): success {np.mean(r['kind'] == 0):.2f} of {n_ep} episodes" in text
  for argv, words in (([str(tiny_run), "--seed", "2"], "--seed 2: "),
                      ([str(tiny_run / "nothing")], "nothing")):
    assert endings.main(argv) == 2
    assert words in capsys.readouterr().err
  with pytest.raises(SystemExit):
    endings.main([str(tiny_run), "--episodes", "0"])
  assert "--episodes 0: allowed: an int >= 1" in capsys.readouterr().err
  with pytest.raises(ValueError, match="--physics mjx: allowed: run, reference, c"):
    endings.endings(str(tiny_run), physics="mjx")
  for physics, integrator in (("run", "RK4"), ("c", "Verlet")):
    with pytest.raises(ValueError, match=f"--integrator {integrator}: allowed: Euler, RK4"):
      endings.endings(str(tiny_run), physics=physics, integrator=integrator)
  # the C model's integrator is swapped (the point mass's own model is Euler's)
  c = {i: endings.endings(str(tiny_run), episodes=2, key=5, physics="c", integrator=i)
       for i in (None, "Euler", "RK4")}
  d = {i: np.concatenate([c[i][g]["final_distance"] for g in env.eval_goal_names]) for i in c}
  np.testing.assert_array_equal(d[None], d["Euler"])
  assert not np.allclose(d["Euler"], d["RK4"], rtol=0, atol=1e-6)
  # --timestep: the model's own step gives its episodes, half of it others; time constants
  # below 2 x the old step (which MuJoCo used as 2 x that step) are raised to it, others kept
  dt0 = float(env.mj_model.opt.timestep)
  c = {s: endings.endings(str(tiny_run), episodes=2, key=5, physics="c", timestep=s)
       for s in (dt0, dt0 / 2)}
  t = {s: np.concatenate([c[s][g]["final_distance"] for g in env.eval_goal_names]) for s in c}
  np.testing.assert_array_equal(t[dt0], d[None])
  assert not np.allclose(t[dt0 / 2], d[None], rtol=0, atol=1e-6)
  m = endings.with_timestep(env.mj_model, dt0 / 2)
  assert m.opt.timestep == dt0 / 2 and env.mj_model.opt.timestep == dt0
  raised = 0
  for name in endings.SOLREF_FIELDS:
    old, new = getattr(env.mj_model, name)[:, 0], getattr(m, name)[:, 0]
    low = (old > 0) & (old < 2 * dt0)
    np.testing.assert_array_equal(new, np.where(low, 2 * dt0, old))
    np.testing.assert_array_equal(getattr(m, name)[:, 1], getattr(env.mj_model, name)[:, 1])
    raised += int(low.sum())
  assert raised > 0  # the point maze's contacts use MuJoCo's default 0.02 at 0.02 s
  for physics, dt in (("run", dt0), ("c", 0.03), ("c", -dt0)):
    with pytest.raises(ValueError, match=f"--timestep {dt}: allowed: seconds > 0 dividing"):
      endings.endings(str(tiny_run), episodes=2, physics=physics, timestep=dt)


def test_keep_every_keeps_those_checkpoints_beside_the_newest(tmp_path):
  """keep_checkpoints=1 keep_every=2 on 3 evaluation blocks: checkpoint 1 is deleted, 2 (a
  multiple of 2) and 3 (the newest) stay."""
  out = tmp_path / "keep"
  args = [a.replace("steps=1600", "steps=2400") for a in TINY]
  assert run.main(args + ["algo=hiro", "keep_checkpoints=1", "keep_every=2", f"out={out}"]) == 0
  assert sorted(int(d) for d in os.listdir(out / "checkpoints") if d.isdigit()) == [2, 3]
  assert sorted(f for f in os.listdir(out / "checkpoints") if not f.isdigit()) == [
      "digest-2.json", "digest-3.json"]  # a deleted checkpoint's digests go with it


@pytest.mark.parametrize("flag", ["--help", "-h"])
def test_help_lists_the_groups_their_choices_and_the_common_keys(flag, capsys):
  """`run.py --help` exits 0 with the usage, each config group's choices as its folder holds
  them (the default first), and config.yaml's top-level keys with their defaults and comments."""
  assert run.main([flag]) == 0
  text = capsys.readouterr().out
  assert text.startswith("usage: python experiments/run.py [key=value ...]")
  flat = " ".join(text.split())
  for group, default in (("env", "pointmaze"), ("algo", "hiro"), ("schedule", "paper")):
    names = sorted(f[:-5] for f in os.listdir(os.path.join(run.CONFIG_DIR, group))
                   if f.endswith(".yaml"))
    choices = ", ".join(n for n in names if n != default)
    assert f"{group}= {default} (default); {choices}" in flat, group
  assert "seeds=1 seeds run vmapped in one program" in flat
  assert ("keep_every=null also keep every checkpoint whose index is a multiple of this "
          "(orbax's keep_period)") in flat
  assert "resume=false continue the run in `out` from its last checkpoint" in flat


def test_estimate_line_adds_the_blocks_left_to_the_time_so_far():
  line = run.estimate_line(600.0, 120.0, 30, 40, [run.FAST_HINT])
  assert line == ("run.py: estimated wall-clock for the whole run: 1.2 h (10.0 min so far, 30 of "
                  "40 blocks left at 120 s each); to cut it, " + run.FAST_HINT)
  assert run.estimate_line(30.0, 10.0, 3, 5, []).startswith(
      "run.py: estimated wall-clock for the whole run: 1.0 min (0.5 min so far, 3 of 5 blocks")
  cfg = run.compose(TINY + ["algo=hiro"])  # 2 seeds vmapped
  hints = run.cost_hints(cfg, TINY)
  assert hints[0] == run.FAST_HINT and len(hints) == (2 if len(os.sched_getaffinity(0)) > 1 else 1)
  assert run.FAST_HINT not in run.cost_hints(cfg, TINY + ["schedule=fast"])
  assert run.cost_hints(run.compose(TINY + ["workers=1", "seeds=1"]), ["schedule=fast"]) == []


def test_a_run_prints_its_estimated_wall_clock_after_its_first_timed_block(tmp_path, capsys):
  """3 blocks: after the second (the first without compiling), one line whose total is the time
  so far plus the one block left at the second block's time, with the CPU's hints."""
  import re
  args = [a.replace("steps=1600", "steps=2400") for a in TINY] + ["algo=hiro"]
  assert run.main(args + [f"out={tmp_path / 'eta'}"]) == 0
  lines = [ln for ln in capsys.readouterr().out.splitlines() if "estimated wall-clock" in ln]
  assert len(lines) == 1, lines
  m = re.search(r"run: ([\d.]+) (min|h) \(([\d.]+) min so far, 1 of 3 blocks left at (\d+) s each\)",
                lines[0])
  assert m, lines[0]
  total = float(m[1]) * (60 if m[2] == "min" else 3600)
  assert total == pytest.approx(float(m[3]) * 60 + float(m[4]), abs=0.05 * 60 + 0.5 + 3)
  assert run.FAST_HINT in lines[0]
