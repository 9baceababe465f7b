"""experiments/merge_dips.py: HiRL's merge steps as the trainer has them, and the success by
steps since the last merge on synthetic rows with a known answer."""

import os
import sys

import pytest
import yaml

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                "experiments"))
import merge_dips  # noqa: E402
import results  # noqa: E402
import run  # noqa: E402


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


def test_main_on_a_run_folder_and_its_refusals(tmp_path, capsys):
  d = tmp_path / "run"
  d.mkdir()
  (d / "config.yaml").write_text(yaml.safe_dump(
      {"algo": "hirl", "seeds": 8, "steps": 24, "eval_every": 2,  # 2 of 8 seeds finished
       "train": {"t_init": 0, "t_student": 10}}))
  results.write_csv(str(d / "metrics.csv"), [{**r, "seconds": 1.0} for r in _rows()])
  assert merge_dips.main([str(d), "--goal", "a"]) == 0
  out = capsys.readouterr().out
  assert "hirl (run), 2 seeds, goals a; 2 merges every 10 steps from 10" in out
  lines = [l.split() for l in out.splitlines()[2:]]
  assert lines == [["0", "0.00", "4"], ["2", "1.00", "4"], ["4", "0.75", "2"]]
  assert merge_dips.main([str(d), "--goal", "a", "--goal", "zz"]) == 2
  assert "--goal zz: not an eval goal" in capsys.readouterr().err
  assert merge_dips.main([str(d), "--every", "0"]) == 2
  assert merge_dips.main([str(tmp_path / "none")]) == 2
  assert "not a run folder" in capsys.readouterr().err
