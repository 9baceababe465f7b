"""experiments/pool.py on synthetic run folders: the pooled seeds' results, and its refusals;
compare.py --paired on such folders and the paired tests behind it (results.sign_test)."""

import json
import os

import pytest
import yaml

from experiments import compare  # noqa: E402
from experiments import pool  # noqa: E402
from experiments import results  # noqa: E402
from hirl_jax import run_folder

GOALS = ("16,0", "0,16")


def _run(folder, seed, success, steps=(100, 200), changes=None, **more):
  """A run folder as run.py leaves it: success[k][i] is seed k's success at steps[i] on the
  first goal (the second goal's is 1 minus it)."""
  os.makedirs(folder)
  config = {"seeds": len(success), "seed": seed, "steps": steps[-1], "out": str(folder),
            "compile": "optimized", "train": {"num_envs": 4, "batch_size": 100},
            "hyper": {"lo": {"actor_lr": 1e-4}}, "env": "pointmaze", "algo": "hiro"}
  for key, value in {**(changes or {}), **more}.items():
    *path, last = key.split(".")
    d = config
    for p in path:
      d = d[p]
    d[last] = value
  with open(os.path.join(folder, "config.yaml"), "w") as f:
    yaml.safe_dump(config, f)
  rows = [{"step": step, "seconds": 10.0 * step, "seed": k, "goal": g,
           "success": v if g == GOALS[0] else 1.0 - v}
          for k, vs in enumerate(success) for step, v in zip(steps, vs) for g in GOALS]
  run_folder.write_csv(os.path.join(folder, "metrics.csv"), rows)
  run_folder.write_json(os.path.join(folder, "summary.json"),
                     results.summarize(run_folder.read_rows(os.path.join(folder, "metrics.csv")),
                                       list(GOALS), len(success)))
  return str(folder)


def test_pooled_seeds_keep_their_results_and_sources(tmp_path, capsys):
  a = _run(tmp_path / "a", 0, [[0.9, 0.5], [0.0, 0.0]])
  b = _run(tmp_path / "b", 8, [[0.2, 1.0], [0.8, 0.1], [0.0, 0.3]])
  out = tmp_path / "pooled"
  assert pool.main([a, b, "--out", str(out)]) == 0
  s = json.loads((out / "summary.json").read_text())
  assert s["seeds"] == 5 and s["step"] == 200
  assert s["final_success"]["16,0"] == [0.5, 0.0, 1.0, 0.1, 0.3]
  assert s["best_success"]["16,0"] == [0.9, 0.0, 1.0, 0.8, 0.3]
  assert s["best_success"]["0,16"] == [0.5, 1.0, 0.8, 0.9, 1.0]
  assert s["first_success"]["16,0"]["steps"] == [100, None, 200, 100, None]
  assert s["first_success"]["16,0"]["seconds"] == [1000.0, None, 2000.0, 1000.0, None]
  c = yaml.safe_load((out / "config.yaml").read_text())
  assert c["seeds"] == 5 and "seed" not in c and c["train"]["batch_size"] == 100
  assert c["out"] == str(out)
  assert [(p["seed"], p["seeds"]) for p in c["pooled_from"]] == [(0, [0, 1]), (8, [2, 3, 4])]
  assert [p["out"] for p in c["pooled_from"]] == [a, b]  # as given
  assert [p["clock_seeds"] for p in c["pooled_from"]] == [2, 3]  # 2 and 3 vmapped seeds
  assert (out / "learning_curves.png").stat().st_size > 0
  assert (out / "best_final.png").stat().st_size > 0
  assert "5 seeds from 2 runs" in capsys.readouterr().out
  # compare.py reads the pool as one run of 5 seeds
  assert compare.main([str(out), a, "--out", str(tmp_path / "cmp")]) == 0
  table = capsys.readouterr().out
  assert "hiro (pooled)" in table
  # the pool's runs had 2 and 3 seeds on their clocks: its minutes are marked as not comparable
  assert _clock_column(table, "hiro (pooled)") == {"?"}
  assert _clock_column(table, "hiro (a)") == {"2"}
  assert "clocks differ or are unknown" in table


def _clock_column(table, label):
  """The `clock` cells of compare.py's first table's rows for the run `label`."""
  first = table.split("\nagainst ")[0]
  return {l.split()[-1] for l in first.splitlines() if l.startswith(label)}


@pytest.mark.parametrize("config,want", [
    ({"algo": "hiro", "seeds": 8}, 8),  # vmapped, made before `workers` existed
    ({"algo": "hiro", "seeds": 8, "workers": 1, "only_seed": None}, 8),
    ({"algo": "hiro", "seeds": 8, "workers": 2, "only_seed": None}, 1),  # a process per seed
    ({"algo": "hiro", "seeds": 1, "workers": 1, "only_seed": 3}, 1),
    ({"algo": "brax_sac", "seeds": 4, "workers": 1}, 1),  # one seed after another
    ({"algo": "hiro", "pooled_from": [{"clock_seeds": 1}, {"clock_seeds": 1}]}, 1),
    ({"algo": "hiro", "pooled_from": [{"clock_seeds": 8}, {"clock_seeds": 4}]}, None),
    ({"algo": "hiro", "pooled_from": [{"out": "made before clock_seeds"}]}, None),
])
def test_clock_seeds(config, want):
  assert results.clock_seeds(config) == want


def test_runs_with_one_clock_compare_their_minutes(tmp_path, capsys):
  """Pools of seed processes (workers=2) keep clock 1 and compare.py prints no warning."""
  a = _run(tmp_path / "a", 0, [[0.9, 0.5], [0.0, 0.0]], workers=2)
  b = _run(tmp_path / "b", 8, [[0.2, 1.0]], workers=2)
  c = _run(tmp_path / "c", 1, [[0.2, 1.0]], workers=2)
  assert pool.main([a, b, "--out", str(tmp_path / "ab")]) == 0
  assert compare.main([str(tmp_path / "ab"), c, "--out", str(tmp_path / "cmp")]) == 0
  table = capsys.readouterr().out
  assert _clock_column(table, "hiro (ab)") == _clock_column(table, "hiro (c)") == {"1"}
  assert "clocks differ" not in table


def test_at_step_pools_a_run_stopped_early(tmp_path):
  a = _run(tmp_path / "a", 0, [[0.9, 0.5]], changes={"steps": 300})  # stopped at 200
  b = _run(tmp_path / "b", 1, [[0.2, 1.0, 0.0]], steps=(100, 200, 300))
  assert pool.main([a, b, "--out", str(tmp_path / "p")]) == 2
  assert pool.main([a, b, "--out", str(tmp_path / "p"), "--at-step", "150"]) == 2
  assert pool.main([a, b, "--out", str(tmp_path / "p"), "--at-step", "200"]) == 0
  s = json.loads((tmp_path / "p" / "summary.json").read_text())
  assert s["step"] == 200 and s["final_success"]["16,0"] == [0.5, 1.0]
  assert yaml.safe_load((tmp_path / "p" / "config.yaml").read_text())["pooled_at_step"] == 200


@pytest.mark.parametrize("change, words", [
    ({"hyper.lo.actor_lr": 3e-4}, ["hyper.lo.actor_lr", "0.0003", "0.0001"]),
    ({"algo": "hirl"}, ["algo", "'hirl'", "'hiro'"]),
    ({"train.correction_random": 4}, ["train.correction_random", "4", "None"]),
    ({"steps": 300}, ["steps", "300", "200"]),  # HiRL's phases and beta follow the budget
    ({"seed": 0}, ["seed=0", "related streams"]),  # a's root seed
])
def test_runs_of_other_experiments_or_the_same_root_seed_are_refused(tmp_path, capsys, change,
                                                                      words):
  a = _run(tmp_path / "a", 0, [[0.9, 0.5]])
  b = _run(tmp_path / "b", 1, [[0.2, 1.0]], changes=change)
  assert pool.main([a, b, "--out", str(tmp_path / "p")]) == 2
  err = capsys.readouterr().err
  assert err.count("\n") == 1 and all(w in err for w in words), err
  assert not (tmp_path / "p").exists()


def test_runner_settings_may_differ_and_allowed_keys_are_recorded(tmp_path):
  a = _run(tmp_path / "a", 0, [[0.9, 0.5]])
  b = _run(tmp_path / "b", 1, [[0.2, 1.0]], compile="quick")
  assert pool.main([a, b, "--out", str(tmp_path / "p")]) == 0
  assert "pooled_differences" not in yaml.safe_load((tmp_path / "p" / "config.yaml").read_text())
  c = _run(tmp_path / "c", 2, [[0.2, 1.0]], changes={"train.shared_first_layer": True,
                                                      "train.batch_size": 50})
  assert pool.main([a, c, "--out", str(tmp_path / "q"), "--allow",
                    "train.shared_first_layer"]) == 2  # batch_size is not allowed
  assert pool.main([a, c, "--out", str(tmp_path / "q"), "--allow", "train.shared_first_layer",
                    "--allow", "train.batch_size"]) == 0
  assert yaml.safe_load((tmp_path / "q" / "config.yaml").read_text())["pooled_differences"] == {
      "train.batch_size": [100, 50], "train.shared_first_layer": [None, True]}


def test_a_run_without_a_key_added_since_pools_at_its_old_value(tmp_path, capsys):
  """A config.yaml without train.student_init (written before it existed) pools with a run at
  "fresh", its behaviour then, and not with one at "teacher"; the pool records "fresh"."""
  a = _run(tmp_path / "a", 0, [[0.9, 0.5]])
  b = _run(tmp_path / "b", 1, [[0.2, 1.0]], changes={"train.student_init": "fresh"})
  c = _run(tmp_path / "c", 2, [[0.2, 1.0]], changes={"train.student_init": "teacher"})
  assert "student_init" not in yaml.safe_load(open(os.path.join(a, "config.yaml")))["train"]
  assert pool.main([a, b, "--out", str(tmp_path / "p")]) == 0
  assert yaml.safe_load((tmp_path / "p" / "config.yaml").read_text())["train"][
      "student_init"] == "fresh"
  assert pool.main([a, c, "--out", str(tmp_path / "q")]) == 2
  err = capsys.readouterr().err
  assert "train.student_init is 'teacher'" in err and "but 'fresh'" in err, err


def test_a_run_listing_a_key_its_algorithm_now_fixes_pools_without_it(tmp_path):
  """An older config.yaml lists train.relabel (hiro's is true), which the algorithm's name now
  fixes: it pools with a run that lacks the key, and the pool does not list it."""
  a = _run(tmp_path / "a", 0, [[0.9, 0.5]], changes={"train.relabel": True})
  b = _run(tmp_path / "b", 1, [[0.2, 1.0]])
  assert pool.main([a, b, "--out", str(tmp_path / "p")]) == 0
  assert "relabel" not in yaml.safe_load((tmp_path / "p" / "config.yaml").read_text())["train"]


def test_other_refusals(tmp_path, capsys):
  a = _run(tmp_path / "a", 0, [[0.9, 0.5]])
  b = _run(tmp_path / "b", 1, [[0.2, 1.0]])
  assert pool.main([a, "--out", str(tmp_path / "p")]) == 2  # one run
  assert pool.main([a, str(tmp_path), "--out", str(tmp_path / "p")]) == 2  # not a run folder
  assert pool.main([a, b, "--out", a]) == 2  # would overwrite a run
  assert pool.main([a, b, "--out", str(tmp_path / "p")]) == 0
  c = _run(tmp_path / "c", 2, [[0.2, 1.0]])
  capsys.readouterr()
  assert pool.main([str(tmp_path / "p"), c, "--out", str(tmp_path / "q")]) == 2  # a pool
  assert "itself a pool" in capsys.readouterr().err
  d = _run(tmp_path / "d", 3, [[0.2, 1.0]])
  cfg = yaml.safe_load(open(os.path.join(d, "config.yaml")))
  cfg["seeds"] = 2  # a run whose second seed wrote nothing
  yaml.safe_dump(cfg, open(os.path.join(d, "config.yaml"), "w"))
  assert pool.main([a, d, "--out", str(tmp_path / "r")]) == 2
  assert "seeds [0]" in capsys.readouterr().err


def test_sign_test_and_paired_reached_have_known_answers():
  assert results.sign_test([1.0] * 11 + [0.0] * 3, [0.0] * 11 + [0.0] * 3) == {
      "wins": 11, "losses": 0, "ties": 3, "p": pytest.approx(2 / 2 ** 11)}
  assert results.sign_test([1, 1, 1, 0], [0, 0, 0, 1])["p"] == pytest.approx(10 / 16)
  assert results.sign_test([0.5, 0.5], [0.5, 0.5]) == {"wins": 0, "losses": 0, "ties": 2,
                                                       "p": 1.0}
  with pytest.raises(ValueError, match="3 values against 2"):
    results.sign_test([1, 0, 1], [0, 1])
  # the 300 comes after the budget of 250: never, like None
  r = results.paired_reached([100, None, 200, None, 300], [None, None, 100, 50, None], 250)
  assert r == {"both": 1, "first_only": 1, "other_only": 1, "neither": 2, "p": 1.0}
  r = results.paired_reached([100] * 9, [None] * 9, 250)
  assert r["first_only"] == 9 and r["p"] == pytest.approx(2 / 2 ** 9)


def test_seed_streams_of_runs_and_pools():
  assert results.seed_streams({"seed": 3, "seeds": 2}) == [(3, 2, 0), (3, 2, 1)]
  pooled = {"pooled_from": [{"seed": 0, "seeds": [0, 1]}, {"seed": 8, "seeds": [2]}]}
  assert results.seed_streams(pooled) == [(0, 2, 0), (0, 2, 1), (8, 1, 0)]
  # split(PRNGKey(0), 3)[0] need not be split(PRNGKey(0), 2)[0]: other seed counts do not pair
  assert results.seed_streams({"seed": 0, "seeds": 3})[:2] != results.seed_streams(pooled)[:2]


def test_compare_paired_reads_seed_i_against_seed_i(tmp_path, capsys):
  a = _run(tmp_path / "a", 0, [[0.9, 1.0], [0.0, 0.0], [0.5, 0.9]])
  b = _run(tmp_path / "b", 0, [[0.0, 0.2], [0.0, 0.0], [0.9, 0.1]])
  assert compare.main([a, b, "--out", str(tmp_path / "cmp"), "--paired"]) == 0
  out = capsys.readouterr().out
  paired = out[out.index("paired by seed"):].splitlines()
  rows = {line.split()[2]: line.split()[3:] for line in paired if line.startswith("hiro (b)")}
  # 16,0 final: a 1.0, 0.0, 0.9 against b 0.2, 0.0, 0.1; reached >= 0.8: a seeds 0 and 2, b 2
  assert rows["16,0"] == ["2/0/1", "0.500", "1/1/0/1", "1.000"]
  # 0,16 (1 - the first goal's): final 0.0, 1.0, 0.1 against 0.8, 1.0, 0.9; reached: a seed
  # 1, b all three
  assert rows["0,16"] == ["0/2/1", "0.500", "1/0/2/0", "0.500"]
  assert "paired by seed" not in _compare(a, b, tmp_path, capsys)  # only when asked


def _compare(a, b, tmp_path, capsys):
  assert compare.main([a, b, "--out", str(tmp_path / "cmp")]) == 0
  return capsys.readouterr().out


def test_compare_paired_refuses_runs_that_do_not_share_keys(tmp_path, capsys):
  a = _run(tmp_path / "a", 0, [[0.9, 1.0], [0.0, 0.0]])
  other_root = _run(tmp_path / "b", 1, [[0.0, 0.2], [0.0, 0.0]])
  more_seeds = _run(tmp_path / "c", 0, [[0.0, 0.2], [0.0, 0.0], [0.1, 0.1]])
  for b, words in ((other_root, "seed=1, seeds=2 against seed=0, seeds=2"),
                   (more_seeds, "seed=0, seeds=3 against seed=0, seeds=2")):
    assert compare.main([a, b, "--out", str(tmp_path / "cmp"), "--paired"]) == 2
    err = capsys.readouterr().err
    assert "--paired" in err and words in err, err
  assert compare.main([a, "--out", str(tmp_path / "cmp"), "--paired"]) == 2
  assert "--paired needs two or more runs" in capsys.readouterr().err


def test_compare_paired_pairs_pools_of_the_same_runs(tmp_path, capsys):
  pools = []
  for name, x in (("p", 0.9), ("q", 0.1)):  # two algorithms, each run at roots 0 and 8
    r0 = _run(tmp_path / f"{name}0", 0, [[x, x]])
    r8 = _run(tmp_path / f"{name}8", 8, [[x, x], [x, x]])
    assert pool.main([r0, r8, "--out", str(tmp_path / name)]) == 0
    pools.append(str(tmp_path / name))
  capsys.readouterr()
  assert compare.main(pools + ["--out", str(tmp_path / "cmp"), "--paired"]) == 0
  line = [l for l in capsys.readouterr().out.splitlines() if l.startswith("hiro (q)")][-2]
  assert line.split()[3:] == ["3/0/0", "0.250", "0/3/0/0", "0.250"]
  swapped = str(tmp_path / "r")  # the same runs pooled the other way round: seeds in other order
  assert pool.main([str(tmp_path / "q8"), str(tmp_path / "q0"), "--out", swapped]) == 0
  assert compare.main([pools[0], swapped, "--out", str(tmp_path / "cmp"), "--paired"]) == 2
  assert "a pool of seed=8 (2 seeds), seed=0 (1 seed)" in capsys.readouterr().err


def test_compare_paired_reads_the_seeds_both_runs_have_finished(tmp_path, capsys):
  # a workers=2 run stopped after 2 of its 3 seeds: its summary holds seeds 0 and 1
  a = _run(tmp_path / "a", 0, [[0.9, 1.0], [0.9, 1.0], [0.0, 0.0]])
  b = _run(tmp_path / "b", 0, [[0.0, 0.0], [0.0, 0.0]], seeds=3, workers=2)
  assert compare.main([a, b, "--out", str(tmp_path / "cmp"), "--paired"]) == 0
  out = capsys.readouterr().out
  assert "hiro (b): seeds 0-1 only, the ones both runs have finished" in out
  row = [l for l in out.splitlines() if l.startswith("hiro (b)")][-2].split()
  assert row[2:] == ["16,0", "2/0/0", "0.500", "0/2/0/0", "0.500"]


def test_compare_tail_prints_each_seeds_held_success(tmp_path, capsys):
  """--tail K: each seed's mean success over its last K evaluations (with --at-step, the last K
  up to it) and the first run against the others; more evaluations than a run has, or K < 1,
  are refused."""
  steps = (100, 200, 300)
  a = _run(tmp_path / "a", 0, [[0.0, 1.0, 0.5], [0.2, 0.4, 0.0]], steps=steps)
  b = _run(tmp_path / "b", 8, [[1.0, 0.0, 0.0], [0.6, 0.6, 0.9]], steps=steps)
  assert compare.main([a, b, "--out", str(tmp_path / "cmp"), "--tail", "2"]) == 0
  out = capsys.readouterr().out
  held = out[out.index("held: each seed's mean success over its last 2 evaluations"):]
  line = lambda run, goal: next(x for x in held.splitlines()
                                if x.startswith(f"hiro ({run})") and x.split()[2] == goal)
  assert line("a", "16,0").split()[-2:] == ["0.75", "0.20"]
  assert line("b", "16,0").split()[-2:] == ["0.00", "0.75"]
  assert line("a", "0,16").split()[-2:] == ["0.25", "0.80"]  # 1 minus the first goal's
  assert "against hiro (a)" in held
  assert compare.main([a, "--out", str(tmp_path / "cmp"), "--tail", "2", "--at-step", "200"]) == 0
  held = capsys.readouterr().out
  assert next(x for x in held.splitlines()[::-1] if x.startswith("hiro (a)") and " 16,0 " in x
              ).split()[-2:] == ["0.50", "0.30"]
  assert compare.main([a, "--out", str(tmp_path / "cmp"), "--tail", "4"]) == 2
  assert "--tail 4: only 3 evaluations" in capsys.readouterr().err
  assert compare.main([a, "--out", str(tmp_path / "cmp"), "--tail", "0"]) == 2
  assert "--tail 0" in capsys.readouterr().err


def test_steal_summary_weights_each_block_by_its_seconds():
  rows = [{"step": step, "seconds": secs, "seed": seed, "goal": g, "success": 0.0, "steal": steal}
          for seed, step, secs, steal in [(0, 100, 100.0, 0.0), (0, 200, 400.0, 0.3),
                                          (1, 100, 100.0, None), (1, 200, 200.0, 0.1)]
          for g in GOALS]  # a row per goal, one block per (seed, step)
  st = results.steal_summary(rows)
  # seed 0's blocks last 100 s and 300 s, seed 1's second 100 s (its first has no reading)
  assert st["mean"] == pytest.approx((0.0 * 100 + 0.3 * 300 + 0.1 * 100) / 500)
  assert st["max"] == 0.3 and st["blocks"] == 3
  assert results.steal_summary([{**r, "steal": None} for r in rows]) is None


def test_compare_prints_each_runs_steal(tmp_path, capsys):
  a = _run(tmp_path / "a", 0, [[0.9, 0.5]])  # no steal column, as runs written before it existed
  b = _run(tmp_path / "b", 1, [[0.2, 1.0]])
  path = os.path.join(b, "metrics.csv")
  rows = run_folder.read_rows(path)
  for r in rows:  # blocks of 1,000 s each: 0.1 then 0.3
    r["steal"] = 0.1 if r["step"] == 100 else 0.3
  run_folder.write_csv(path, rows)
  assert compare.main([a, b, "--out", str(tmp_path / "cmp")]) == 0
  lines = capsys.readouterr().out.splitlines()
  steal = lines[[l.startswith("steal:") for l in lines].index(True) + 1:][:2]
  assert steal[0].split() == ["hiro", "(a)", "not", "recorded", "(a", "run", "made", "before",
                              "the", "column)"]
  assert steal[1].split() == ["hiro", "(b)", "mean", "20.0%,", "max", "30.0%", "over", "2",
                              "blocks"]


EPYC = {"from_step": 0, "cpu": "AMD EPYC", "cpu_family": "25", "cpu_model": "17",
        "isa": ["avx2", "avx512f"], "cores": 2, "machine": "x86_64", "jax": "0.10.2",
        "jaxlib": "0.10.2"}


def test_machines_of_a_run_a_workers_run_and_a_pool(tmp_path, capsys):
  a = _run(tmp_path / "a", 0, [[0.9, 0.5]])  # made before machine.json
  b = _run(tmp_path / "b", 1, [[0.2, 1.0]])
  resumed_on = {**EPYC, "from_step": 100, "cpu": "Intel Xeon", "cpu_family": "6",
                "cpu_model": "143", "isa": ["avx2"], "cores": 1}
  run_folder.write_json(os.path.join(b, "machine.json"), [EPYC, resumed_on])
  assert run_folder.machines(a) == [] and run_folder.machines(b) == [EPYC, resumed_on]
  assert results.describe_machine(EPYC) == "AMD EPYC (family 25 model 17; avx2, avx512f), 2 cores, jax 0.10.2"
  assert results.describe_machine({}) == "unknown CPU"
  assert results.describe_machine({**EPYC, "backend": "cpu", "device": "cpu"}) == (
      results.describe_machine(EPYC))
  assert results.describe_machine({**EPYC, "backend": "gpu", "device": "NVIDIA H100"}) == (
      results.describe_machine(EPYC) + ", on gpu (NVIDIA H100)")
  w = _run(tmp_path / "w", 2, [[0.2, 1.0], [0.8, 0.1]], workers=2)  # seeds in seed-<i>/
  for s in (0, 1):
    os.makedirs(os.path.join(w, f"seed-{s}"))
    run_folder.write_json(os.path.join(w, f"seed-{s}", "machine.json"), [{**EPYC, "cores": 1}])
  assert run_folder.machines(w) == [{**EPYC, "cores": 1, "seed": 0}, {**EPYC, "cores": 1, "seed": 1}]
  assert compare.main([a, b, w, "--out", str(tmp_path / "cmp")]) == 0
  lines = capsys.readouterr().out.splitlines()
  at = [l.startswith("machine:") for l in lines].index(True)
  assert lines[at + 1].split()[2:] == ["not", "recorded", "(a", "run", "made", "before",
                                       "machine.json)"]
  assert lines[at + 2].split(None, 2)[2] == ("AMD EPYC (family 25 model 17; avx2, avx512f), "
                                              "2 cores, jax 0.10.2; Intel Xeon (family 6 model "
                                              "143; avx2), 1 core, jax 0.10.2")
  assert lines[at + 3].split(None, 2)[2] == ("AMD EPYC (family 25 model 17; avx2, avx512f), "
                                              "1 core, jax 0.10.2")  # both seeds' machine once
  assert pool.main([a, b, "--out", str(tmp_path / "p")]) == 0
  gathered = json.loads((tmp_path / "p" / "machine.json").read_text())
  assert gathered == [{"run": a}, {**EPYC, "run": b}, {**resumed_on, "run": b}]
