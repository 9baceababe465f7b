"""experiments/merge_dips.py: HiRL's merge steps as the trainer has them, and the success by
steps since the last merge on synthetic rows with a known answer."""


import pytest
import yaml

from experiments import merge_dips  # noqa: E402
from hirl_jax import run_folder
from experiments import run  # noqa: E402


@pytest.mark.parametrize("steps", [600000, 604000, 50000])
def test_merge_steps_are_the_trainers_phase_ends(steps):
  cfg = run.compose(["env=pointswitchback", "algo=hirl", f"steps={steps}"])
  _, trainer, _, _ = run.build(cfg)
  m = merge_dips.run_merge_steps(yaml.safe_load(run._config_text(cfg)))
  assert len(m) == trainer.n_phases
  total = trainer.cfg.total_steps  # 54000 for steps=50000: whole 6000-step eval blocks
  assert m[0] == 20000 and m[-1] <= total and m[-1] + cfg.train.t_student > total
  assert all(b - a == 8000 for a, b in zip(m, m[1:]))


def _rows():
  # merges at 10 and 20; success 0 at a merge's step, 1 two steps later, on goal "a";
  # goal "b" always 0.5; one row before the first merge that must be left out
  rows = [{"step": 4, "seed": 0, "goal": "a", "success": 9.0}]
  for seed in (0, 1):
    for step, v in ((10, 0.0), (12, 1.0), (20, 0.0), (22, 1.0), (24, 0.5 + 0.5 * seed)):
      rows.append({"step": step, "seed": seed, "goal": "a", "success": v})
      rows.append({"step": step, "seed": seed, "goal": "b", "success": 0.5})
  return rows


def test_success_by_steps_since_the_last_merge():
  t = merge_dips.by_offset(_rows(), [10, 20], {"a"})
  assert t == {(0, 0): (0.0, 4), (0, 2): (1.0, 4), (0, 4): (0.75, 2)}
  both = merge_dips.by_offset(_rows(), [10, 20], {"a", "b"})
  assert both[(0, 0)] == (0.25, 8)
  windows = merge_dips.by_offset(_rows(), [10, 20], {"a"}, every=20)
  assert windows == {(0, 0): (0.0, 2), (0, 2): (1.0, 2), (1, 0): (0.0, 2), (1, 2): (1.0, 2),
                     (1, 4): (0.75, 2)}
  assert merge_dips.by_offset(_rows(), [], {"a"}) == {}


def _run_folder(tmp_path):
  """A real HiRL config (t_init 12000, t_student 8000: merges at 20000, 28000 and 36000) with 8
  seeds of which 2 finished, and the synthetic rows at 12000 + 800 x step (their merges at 10
  and 20 become 20000 and 28000). -> (folder, its rows)"""
  d = tmp_path / "run"
  d.mkdir()
  cfg = run.compose(["env=pointswitchback", "algo=hirl", "seeds=8", "steps=36000",
                     "eval_every=2000"])
  (d / "config.yaml").write_text(run._config_text(cfg))
  rows = [{**r, "step": 12000 + 800 * r["step"], "seconds": 1.0} for r in _rows()]
  run_folder.write_csv(str(d / "metrics.csv"), rows)
  return d, rows


def test_main_on_a_run_folder_and_its_refusals(tmp_path, capsys):
  d, rows = _run_folder(tmp_path)
  assert merge_dips.main([str(d), "--goal", "a"]) == 0
  out = capsys.readouterr().out
  assert "hirl (run), 2 seeds, goals a; 3 merges every 8000 steps from 20000" in out
  lines = [l.split() for l in out.splitlines()[2:]]
  assert lines == [["0", "0.00", "4"], ["1600", "1.00", "4"], ["3200", "0.75", "2"]]
  assert merge_dips.main([str(d), "--goal", "a", "--goal", "zz"]) == 2
  assert "--goal zz: not an eval goal" in capsys.readouterr().err
  assert merge_dips.main([str(d), "--every", "0"]) == 2
  assert merge_dips.main([str(tmp_path / "none")]) == 2
  assert "not a run folder" in capsys.readouterr().err
  brax = tmp_path / "brax"  # no TrainConfig behind it: refused, naming the algo
  brax.mkdir()
  (brax / "config.yaml").write_text(run._config_text(run.compose(["env=pointmaze",
                                                                   "algo=brax_sac"])))
  run_folder.write_csv(str(brax / "metrics.csv"), rows)
  assert merge_dips.main([str(brax)]) == 2
  assert "brax_sac" in capsys.readouterr().err


def test_falls_by_steps_since_the_last_merge():
  # goal "a" at 0.8: seed 0 holds it at step 4 (9.0) and 12 and falls at the merges 10 and 20;
  # both seeds hold it at 22, and at 24 seed 0 falls (0.5), seed 1 holds (1.0). Goal "b" is
  # 0.5 throughout: never held at 0.8, held and never fallen from at 0.5
  falls = merge_dips.falls_by_offset(_rows(), [10, 20], {"a"}, 0.8)
  assert falls == {0: (3, 3), 4: (2, 1)}
  assert merge_dips.falls_by_offset(_rows(), [10, 20], {"b"}, 0.8) == {}
  assert merge_dips.falls_by_offset(_rows(), [10, 20], {"b"}, 0.5) == {0: (2, 0), 2: (4, 0),
                                                                      4: (2, 0)}
  assert merge_dips.falls_by_offset(_rows(), [], {"a"}, 0.8) == {}


def test_falls_split_test_has_fishers_answer():
  # [[3 fell, 0 held on], [1, 1]]: the hypergeometric gives P = 0.4 (observed) and 0.6, so p = 0.4
  t = merge_dips.split_test({0: (3, 3), 4: (2, 1)}, 2)
  assert t["early"] == (3, 3) and t["late"] == (2, 1)
  assert t["p"] == pytest.approx(0.4)
  # all 10 early ones fall, none of the 10 late: p = 2 / C(20, 10)
  assert merge_dips.split_test({0: (10, 10), 5: (10, 0)}, 5)["p"] == pytest.approx(2 / 184756)
  assert merge_dips.split_test({0: (3, 3)}, 5)["p"] is None  # nothing late to test against


def test_main_counts_falls_and_refuses_bad_levels(tmp_path, capsys):
  d, _ = _run_folder(tmp_path)
  assert merge_dips.main([str(d), "--goal", "a", "--falls", "0.8", "--split", "1600"]) == 0
  lines = [l.split() for l in capsys.readouterr().out.splitlines()[2:]]
  assert lines[:3] == [["0", "3", "3", "1.00"], ["3200", "2", "1", "0.50"],
                       ["all", "5", "4", "0.80"]]
  assert " ".join(lines[3]) == ("fell at < 1600 steps since a merge: 3/3; at >= 1600: 1/2; "
                                "Fisher p = 0.4")
  assert merge_dips.main([str(d), "--falls", "1.5"]) == 2
  assert "--falls 1.5: must be a success level in (0, 1]" in capsys.readouterr().err
  assert merge_dips.main([str(d), "--split", "1600"]) == 2
  assert "--split 1600: needs --falls" in capsys.readouterr().err


def test_recovery_pairs_each_merge_with_a_later_evaluation_in_its_phase():
  # goal "a": 0 at each merge, 1 two steps later, for both seeds (4 pairs, all up); at 4 steps
  # only the second merge has a pair inside a phase (14 is not evaluated), seed 1 ends at 1.0
  assert merge_dips.recovery(_rows(), [10, 20], {"a"}, 2) == [1.0, 1.0, 1.0, 1.0]
  assert sorted(merge_dips.recovery(_rows(), [10, 20], {"a"}, 4)) == [0.5, 1.0]
  # a later evaluation past the next merge belongs to that phase: not paired
  assert merge_dips.recovery(_rows(), [10, 12, 20], {"a"}, 2) == [1.0, 1.0]
  assert merge_dips.recovery(_rows(), [10, 20], {"b"}, 2) == [0.0] * 4


def test_main_prints_the_recovery_and_refuses_bad_offsets(tmp_path, capsys):
  d, _ = _run_folder(tmp_path)  # merges at 20000, 28000, 36000; rows at 20000 + 1600 are 1.0
  assert merge_dips.main([str(d), "--goal", "a", "--recovery", "1600"]) == 0
  out = capsys.readouterr().out.splitlines()
  assert out[1] == ("  success 1600 steps after a merge minus at it: mean +1.000 over 4 (seed, "
                    "goal, merge); 4 up, 0 down, 0 equal; sign test p = 0.12")
  assert merge_dips.main([str(d), "--goal", "a", "--recovery", "800"]) == 0
  assert "no merge with evaluations at it and 800 steps later" in capsys.readouterr().out
  assert merge_dips.main([str(d), "--recovery", "0"]) == 2
  assert "--recovery 0: must be a positive number" in capsys.readouterr().err
  assert merge_dips.main([str(d), "--recovery", "1600", "--falls", "0.8"]) == 2
