"""experiments/run.py end to end on a tiny point-maze run, and its input checks."""

import csv
import json
import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                "experiments"))
import run  # noqa: E402

TINY = ["env=pointmaze", "seeds=2", "steps=1600", "eval_every=800", "eval_episodes=2",
        "train.warmup_steps=400", "train.batch_size=32", "train.buffer_size=2000",
        "train.hidden_lo=[32,32]", "train.hidden_hi=[32,32]", "train.num_envs=2"]


def test_tiny_run_writes_summary_and_metrics(tmp_path, capsys):
  out = tmp_path / "run"
  assert run.main(TINY + ["algo=hiro", f"out={out}"]) == 0
  summary = json.loads((out / "summary.json").read_text())
  goals = ["16,0", "16,16", "0,16"]
  for key in ("final_success", "best_success"):
    assert sorted(summary[key]) == sorted(goals)
    for g in goals:
      assert len(summary[key][g]) == 2 and all(0.0 <= v <= 1.0 for v in summary[key][g])
  for g in goals:
    assert all(b >= f for b, f in zip(summary["best_success"][g], summary["final_success"][g]))
  with open(out / "metrics.csv") as f:
    rows = list(csv.DictReader(f))
  assert len(rows) == 2 * 2 * 3  # evaluations x seeds x goals
  assert {"step", "seed", "goal", "success", "any_success", "return", "lo_critic",
          "hi_critic"} <= set(rows[0])
  assert (out / "config.yaml").exists()
  assert "results in" in capsys.readouterr().out


@pytest.mark.parametrize("args, words", [
    (["env=nope"], ["env"]), (["algo=nope"], ["algo"]), (["train.foo=1"], ["train.foo"]),
    (["steps=0"], ["steps", "0"]), (["seeds=-2"], ["seeds", "-2"]),
    (["eval_every=801"], ["eval_every", "801"]), (["train.batch_size=5000",
                                                   "train.buffer_size=100"], ["batch_size"]),
    (["notkeyvalue"], ["notkeyvalue"])])
def test_bad_input_is_one_line_exit_2(args, words, capsys, tmp_path):
  assert run.main(args + [f"out={tmp_path}/x"]) == 2
  err = capsys.readouterr().err.strip()
  assert len(err.splitlines()) == 1 and all(w in err for w in words), err
  assert not (tmp_path / "x").exists()  # nothing written before the input is known good
