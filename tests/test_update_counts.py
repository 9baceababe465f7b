"""What one training iteration runs, counted where it runs: each level's critic and actor steps
(their Adam step counters) against the paper's schedule, at update_ratio 0.5 on the point maze
and 1.0 in the default ant configuration (15-D goals, update_ratio 1.0, 300-300 networks, batch 100), run for a
few iterations past the warm-up."""

import jax
import jax.numpy as jnp
import numpy as np

import envs
import quick
from doubles import FreePointMaze
from hirl_jax.buffer import buffer_sample
from hirl_jax import algos
from hirl_jax.train import make_train


def _steps(st):
  """Adam steps taken so far by each of the two levels' critics and actors."""
  return {f"{lvl}_{part}": int(getattr(getattr(st, lvl), f"{part}_opt").count)
          for lvl in ("lo", "hi") for part in ("critic", "actor")}


def _per_iteration(trainer, n_iter):
  """The steps each iteration ran, and its logs."""
  st = quick.jit(trainer.init)(jax.random.PRNGKey(0))
  it = quick.jit(trainer.iteration)
  prev, out = _steps(st), []
  for i in range(n_iter):
    st, log = it(st, jnp.int32(i))
    now = _steps(st)
    out.append(({k: now[k] - prev[k] for k in now}, log))
    prev = now
  return st, out


def _expected(cfg, ratio):
  """The paper's schedule scaled by update_ratio: one low critic step per env step, one high
  critic step per high transition (one per c env steps), actors every policy_delay steps."""
  lo = ratio * cfg.steps_per_iter
  hi = ratio * cfg.steps_per_iter / cfg.c
  return {"lo_critic": lo, "lo_actor": lo / cfg.policy_delay,
          "hi_critic": hi, "hi_actor": hi / cfg.policy_delay}


def test_update_counts_per_iteration_point_maze():
  """update_ratio 0.5 here; the ant test below runs 1.0."""
  ratio = 0.5
  env = FreePointMaze(episode_length=100)  # the point maze's test double (tests/doubles.py)
  cfg = algos.train_config("hiro", total_steps=800, eval_every=800, warmup_steps=80,
                        eval_episodes=2, batch_size=32, buffer_size=2_000, hidden_lo=(32, 32),
                        hidden_hi=(32, 32), num_envs=2, update_ratio=ratio)
  trainer = make_train(env, cfg)
  assert cfg.steps_per_iter == 40
  _, runs = _per_iteration(trainer, 4)
  zero = dict.fromkeys(_expected(cfg, ratio), 0)
  assert [r[0] for r in runs[:2]] == [zero, zero]  # warm-up: t = 0, 40 < 80
  for steps, log in runs[2:]:
    assert steps == _expected(cfg, ratio)
    assert bool(log["updated"])
  # half the paper's: 20 low critic steps for 40 env steps, 2 high ones for 4 high transitions
  assert runs[2][0]["lo_critic"] == 20 and runs[2][0]["hi_critic"] == 2


def test_default_ant_configuration_runs():
  """docs/tasks.md §2's configuration on Ant Maze (only the warm-up and the buffer are shortened): the
  paper's update counts, finite losses, and relabeled goals inside the 15-D limits."""
  env = envs.make("antmaze")
  cfg = algos.train_config("hiro", total_steps=1000, eval_every=1000, warmup_steps=40,
                        buffer_size=5_000)
  assert (cfg.goal_space, cfg.update_ratio, cfg.hidden_lo, cfg.hidden_hi, cfg.batch_size) == (
      "full", 1.0, (300, 300), (300, 300), 100)
  trainer = make_train(env, cfg)
  st, runs = _per_iteration(trainer, 4)
  for steps, log in runs[2:]:
    assert steps == _expected(cfg, 1.0) == {"lo_critic": 20, "lo_actor": 10, "hi_critic": 2,
                                            "hi_actor": 1}
    for k in ("lo_critic", "lo_actor", "hi_critic", "hi_actor"):
      assert np.isfinite(float(log[k])) and float(log[k]) != 0.0, k
    assert int(log["nonfinite_losses"]) == 0
  lim = np.asarray(trainer.limits)
  assert lim.shape == (15,)
  rows = buffer_sample(st.hi_buf, jax.random.PRNGKey(1), 100)
  g = np.asarray(trainer.algo.high_batch(trainer, st, rows, jax.random.PRNGKey(2)).action)
  assert g.shape == (100, 15) and np.isfinite(g).all()
  assert (np.abs(g) <= lim + 1e-6).all()
  assert not np.allclose(g, np.asarray(rows["subgoal"]))  # the correction ran
