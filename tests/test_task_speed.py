"""benchmarks/task_speed.py: each case is the runner's own config, its block rate is a block's
iterations and evaluation as timed, and bad cases are refused by name before anything runs."""

import importlib.util
import os
import subprocess

import pytest

from experiments import run

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_spec = importlib.util.spec_from_file_location(
    "task_speed", os.path.join(ROOT, "benchmarks", "task_speed.py"))
ts = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ts)


def test_block_rate_is_a_blocks_steps_over_its_iterations_and_evaluation():
  # 1250 iterations of 40 ms and a 10 s evaluation: 50,000 steps in 60 s
  assert ts.block_rate(50_000, 1250, 0.04, 10.0) == pytest.approx(50_000 / 60.0)
  assert ts.block_rate(50_000, 1250, 0.04, 0.0) == pytest.approx(1000.0)


def test_cases_are_the_runners_configs():
  env, trainer, _, _ = run.build(run.compose(ts.overrides("antpush", "mujoco_c", "hiro", [])))
  assert env.task.name == "antpush" and env.config.physics.backend == "mujoco_c"
  fast = run.build(run.compose(["env=antpush", "algo=hiro", "schedule=fast"]))[1].cfg
  assert trainer.cfg == fast  # schedule=fast's trainer, only the physics' backend differs
  env, _, _, _ = run.build(run.compose(ts.overrides(*ts.parse_case("antfall"), "hiro", [])))
  assert env.task.name == "antfall" and env.config.physics.backend == "mjx"


def test_bad_backend_refused_before_anything_runs(monkeypatch):
  def no_case(*_):
    raise AssertionError("a case ran before the bad one was refused")
  monkeypatch.setattr(ts, "one_case", no_case)
  with pytest.raises(SystemExit, match=r"--cases 'antpush:warp': backend 'warp'; allowed: "
                                       r"mjx, mujoco_c"):
    ts.main(["--cases", "antmaze,antpush:warp"])


def test_a_case_measures_its_block_in_a_fresh_process():
  """The point maze's case end to end, in its own process as main() runs it: the rate it reports
  is its own block's, from the iterations and evaluation it timed."""
  x = ts.one_case(ts.overrides("pointmaze", "mjx", "hiro", []), iters=4, windows=1)
  assert x["iters_per_block"] * x["steps_per_iter"] == x["eval_every"]
  assert x["t_iteration"] > 0 and x["t_evaluation"] > 0
  assert x["sps"] == pytest.approx(ts.block_rate(x["eval_every"], x["iters_per_block"],
                                                 x["t_iteration"], x["t_evaluation"]))
  assert x["eval_goals"] == 3 and x["sps"] < x["train_sps"]  # the evaluation costs time


def test_a_failing_case_says_which(monkeypatch):
  def failed(cmd, **_):
    return subprocess.CompletedProcess(cmd, 1, "", "Traceback ... boom")
  monkeypatch.setattr(ts.subprocess, "run", failed)
  with pytest.raises(RuntimeError, match=r"case \['env=antmaze'.*failed:\nTraceback ... boom"):
    ts.one_case(ts.overrides("antmaze", "mjx", "hiro", []), 1, 1)
