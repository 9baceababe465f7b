"""benchmarks/train_throughput.py: every algorithm it times builds, and its FLOP count follows
the config (the correction's candidates, HiRL's student). Nothing is compiled or timed here."""

import importlib.util
import os

import jax
import jax.numpy as jnp
import pytest

from hirl_jax import hiro

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_spec = importlib.util.spec_from_file_location(
    "train_throughput", os.path.join(ROOT, "benchmarks", "train_throughput.py"))
tt = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(tt)


@pytest.mark.parametrize("algo", ["hiro", "hirl", "hirl_norelabel", "hirl_noex"])
def test_every_algorithm_the_benchmark_times_builds(algo):
  """`--algo hiro,hirl` is the default; HiRL's config must fit a student phase into the
  benchmark's nominal budget (it did not at 84f1812: the hirl case raised)."""
  _, tr, _ = tt.build("pointmaze", algo, [])
  assert tr.cfg.algo.name == algo
  if algo.startswith("hirl"):
    assert tr.n_phases >= 1


@pytest.mark.parametrize("n_random", [4, 8])
def test_the_corrections_flops_follow_its_candidates(n_random):
  """The correction's share of the count (HIRO minus HIRO without it) is its first layer on
  b c per-step and b K per-candidate rows plus the rest of the low-level actor on b K c rows,
  with K the candidates hiro.correction_candidates returns for `correction_random`."""
  sets = [f"correction_random={n_random}"]
  _, tr, _ = tt.build("pointmaze", "hiro", sets)
  _, plain, _ = tt.build("pointmaze", "hiro_norelabel", sets)
  n, b, c, g = tr.lo_nets, tr.cfg.batch_size, tr.cfg.c, len(tr.dims)
  zeros = jnp.zeros((b, n.obs_size))
  k = hiro.correction_candidates(jax.random.PRNGKey(0), jnp.zeros((b, g)), zeros, zeros,
                                 tr.dims, jnp.ones(g), n_random).shape[-2]
  one = (2 * n.hidden[0] * (b * c * n.obs_size + b * k * g)
         + b * k * c * tt.mlp_flops([*n.hidden, n.action_size]))
  assert tt.update_flops(tr) - tt.update_flops(plain) == pytest.approx(tr.n_hi_updates * one)


def test_hirls_count_includes_its_student():
  """HiRL's student runs its own TD3 steps beside the high level's (with or without
  relabeling, the same work), so HiRL counts more than HIRO by the same amount either way."""
  f = {a: tt.update_flops(tt.build("pointmaze", a, [])[1])
       for a in ("hiro", "hirl", "hiro_norelabel", "hirl_norelabel")}
  extra = f["hirl"] - f["hiro"]
  assert extra > 0
  assert f["hirl_norelabel"] - f["hiro_norelabel"] == pytest.approx(extra)


def test_timed_keeps_every_window_and_reports_the_best():
  """benchmarks/process_spread.py reads each call's time (`times`), not only the best: one entry
  per timed call (the warm-up call not among them), threading the donated state through."""
  seen = []

  def step(x):
    seen.append(float(x))
    return x + 1

  times = []
  best, out = tt.timed(step, jnp.zeros(()), reps=4, donated=True, times=times)
  assert len(times) == 4 and best == min(times)
  assert seen == [0.0, 1.0, 2.0, 3.0, 4.0] and float(out) == 5.0


def test_env_sets_reach_the_env_and_the_rest_the_trainer():
  """`--set env.KEY=value` goes to envs.make (a physics A/B such as Maze's timestep), every
  other `--set` to the TrainConfig; an unknown env key fails with envs.make's list."""
  env, tr, _ = tt.build("pointmaze", "hiro", ["env.timestep=0.01", "env.solref_timeconst=0.04",
                                              "batch_size=64"])
  assert env.mj_model.opt.timestep == pytest.approx(0.01) and env.frame_skip == 10
  assert env.config.episode_length == 100  # the task's own env settings are kept
  assert tr.cfg.batch_size == 64 and tr.env is env
  plain, _, _ = tt.build("pointmaze", "hiro", [])
  assert plain.mj_model.opt.timestep == pytest.approx(0.02)
  with pytest.raises(ValueError, match=r"unknown env override\(s\) \['timestepp'\]"):
    tt.build("pointmaze", "hiro", ["env.timestepp=0.01"])
