"""benchmarks/physics_ab.py: the variants it is given are the envs it times, and bad ones are
refused by name before anything compiles."""

import importlib.util
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_spec = importlib.util.spec_from_file_location(
    "physics_ab", os.path.join(ROOT, "benchmarks", "physics_ab.py"))
ab = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ab)


def test_variants_parse_to_envs_make_overrides(monkeypatch):
  assert ab.parse_variant("solver='mjx'; collision='mjx';iterations=3") == {
      "solver": "mjx", "collision": "mjx", "iterations": 3}
  with pytest.raises(SystemExit, match=r"'iterations' is not key=value"):
    ab.parse_variant("iterations")
  with pytest.raises(SystemExit, match=r"solver=mjx is not a Python literal \(quote strings"):
    ab.parse_variant("solver=mjx")

  def no_compile(*_):
    raise AssertionError("compiled before the bad variant was refused")
  monkeypatch.setattr(ab, "compile_rollout", no_compile)
  with pytest.raises(SystemExit, match=r"--variant \"solver='fast'\": solver='fast'; allowed"):
    ab.main(["--task", "pointmaze", "--variant", "solver='fast'"])


def test_each_case_is_timed_against_the_default(capsys, monkeypatch):
  timed = []  # the physics of each env compiled, in order
  compile_rollout = ab.compile_rollout
  monkeypatch.setattr(ab, "compile_rollout", lambda env, *a: (
      timed.append(env.config.physics.iterations), compile_rollout(env, *a))[1])
  out = ab.main(["--task", "pointmaze", "--batches", "2", "--steps", "5", "--rounds", "2",
                 "--variant", "iterations=2"])
  assert timed == [3, 2]  # the default's 3 Newton steps, then the variant's override
  assert set(out) == {(2, "(default)"), (2, "iterations=2")}
  assert out[(2, "(default)")][1] == 1.0
  assert all(rate > 0 and ratio > 0 for rate, ratio in out.values())
  assert "default / this" in capsys.readouterr().out
