"""The brax bridge (envs/brax_bridge.py) and brax's SAC and PPO as baselines in the runner."""

import json
import os
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
from envs import brax_bridge  # noqa: F401  (registers hirl_<task> with brax)

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                "experiments"))
import compare  # noqa: E402
import results  # noqa: E402
import run  # noqa: E402


def test_adapter_gives_the_envs_obs_reward_and_done():
  import brax.envs
  env = envs.make("pointmaze", episode_length=5)
  b = brax.envs.get_environment("hirl_pointmaze", episode_length=5)
  assert isinstance(b, brax.envs.Env) and b.observation_size == 5 + 2 and b.action_size == 2
  lo, hi = env.action_low, env.action_high
  actions = jnp.asarray([[0.5, -1.0], [1.0, 0.2], [-0.3, 0.9], [0.0, 0.0], [1.0, 1.0]])

  @jax.jit
  def both(key):  # the env and the adapter side by side, one compiled program
    def body(c, a):
      s, bs = env.step(c[0], lo + (a + 1) / 2 * (hi - lo)), b.step(c[1], a)
      return (s, bs), (jnp.concatenate([s.obs, s.info["goal"]]), s.reward, s.done, bs.obs,
                       bs.reward, bs.done)
    s, bs = env.reset(key), b.reset(key)
    first = (jnp.concatenate([s.obs, s.info["goal"]]), bs.obs)
    return first, jax.lax.scan(body, (s, bs), actions)[1]

  (obs0, bobs0), (obs, rew, done, bobs, brew, bdone) = both(jax.random.PRNGKey(3))
  np.testing.assert_array_equal(bobs0, obs0)
  np.testing.assert_allclose(bobs, obs, atol=1e-6)
  np.testing.assert_allclose(brew, rew, atol=1e-6)
  # the env's `done` is its time limit only; the adapter has no terminal states, and brax's
  # EpisodeWrapper marks the time limit as truncation (below)
  assert done.tolist() == [False] * 4 + [True]
  assert bdone.dtype == jnp.float32 and (bdone == 0).all()

  w = envs.brax_wrap(b, episode_length=5)

  @jax.jit
  def wrapped(key):
    ws = w.reset(jax.random.split(key, 3))
    def body(ws, _):
      ws = w.step(ws, jnp.zeros((3, 2)))
      return ws, (ws.done, ws.info["truncation"], ws.obs[:, 4], ws.info["goal"])
    return ws.info["goal"], jax.lax.scan(body, ws, None, 6)[1]

  goals0, (wdone, trunc, t_obs, goals) = wrapped(jax.random.PRNGKey(3))
  assert (wdone[:5] == (jnp.arange(5) == 4)[:, None]).all() and (trunc[:5] == wdone[:5]).all()
  # the step that hits the time limit returns a fresh reset (as brax's auto-reset does): new
  # goals, the step counter (in obs) from 0
  np.testing.assert_array_equal(goals[3], goals0)
  assert (jnp.abs(goals[4] - goals0).sum(-1) > 1e-3).all()
  np.testing.assert_allclose(t_obs[3:], [[0.004] * 3, [0.0] * 3, [0.001] * 3], atol=1e-7)
  assert (wdone[5] == 0).all()


def test_eval_goals_are_dealt_round_robin_and_scored_at_the_last_step():
  b = envs.to_brax(envs.make("pointmaze", mode="eval", episode_length=3))
  w = envs.brax_wrap(b, episode_length=3)

  @jax.jit
  def rollout(key):
    ws = w.reset(jax.random.split(key, 6))
    def body(ws, _):
      ws = w.step(ws, jnp.ones((6, 2)))
      return ws, ws.metrics
    return ws.info["goal"], jax.lax.scan(body, ws, None, 3)[1]

  goals, m = rollout(jax.random.PRNGKey(0))
  np.testing.assert_array_equal(goals, b.env.eval_goals[jnp.arange(6) % 3])
  for t in range(3):
    for i in range(3):
      on = (jnp.arange(6) % 3 == i) & (t == 2)
      np.testing.assert_allclose(m[f"final_distance_{i}"][t],
                                 jnp.where(on, m["distance"][t], 0.0), atol=1e-6)
      np.testing.assert_allclose(m[f"success_{i}"][t], jnp.where(on, m["success"][t], 0.0))


def test_brax_sac_learns_the_first_point_maze_goal(tmp_path):
  """algo=brax_sac through the runner: success >= 0.8 on (16, 0) at some evaluation of an
  8k-step run (1.0 at 4.5k and 8k when measured), as flat TD3 does in 20k steps; the files the other algorithms write, and
  TensorBoard scalars equal to metrics.csv's."""
  out = tmp_path / "sac"
  argv = ["env=pointmaze", "algo=brax_sac", "steps=8000", "eval_every=4000", "eval_episodes=5",
          "brax.min_replay_size=1000", "brax.batch_size=128", "logger=csv,tensorboard",
          f"out={out}"]
  assert run.main(argv) == 0
  summary = json.loads((out / "summary.json").read_text())
  assert summary["best_success"]["16,0"][0] >= 0.8, summary
  rows = results.read_rows(str(out / "metrics.csv"))
  assert [r["step"] for r in rows if r["goal"] == "16,0"][-1] >= 8000
  for f in ("config.yaml", "learning_curves.png", "best_final.png"):
    assert (out / f).stat().st_size > 0, f
  tb = results.read_tensorboard(str(out / "tensorboard" / "seed_0"))
  for g in ("16,0", "16,16", "0,16"):
    want = [(r["step"], r["success"]) for r in rows if r["goal"] == g]
    got = tb[f"eval/{results.tag(g)}/success"]
    assert [s for s, _ in got] == [s for s, _ in want]
    np.testing.assert_allclose([v for _, v in got], [v for _, v in want], rtol=1e-6)
  np.testing.assert_allclose([v for _, v in tb["train/critic_loss"]],
                             [r["critic_loss"] for r in rows if r["goal"] == "16,0"], rtol=1e-6)
  # brax_ppo on a tiny budget writes the same files; compare.py overlays the two
  ppo_out = tmp_path / "ppo"
  assert run.main(["env=pointmaze", "algo=brax_ppo", "steps=640", "eval_every=320",
                   "eval_episodes=2", "brax.num_envs=8", "brax.batch_size=8",
                   "brax.num_minibatches=4", f"out={ppo_out}"]) == 0
  ppo_rows = results.read_rows(str(ppo_out / "metrics.csv"))
  assert len(ppo_rows) == 2 * 3 and all(np.isfinite(r["final_distance"]) for r in ppo_rows)
  assert compare.main([str(out), str(ppo_out), "--out", str(tmp_path / "cmp")]) == 0


@pytest.mark.parametrize("args,words", [
    (["algo=brax_sac", "+brax.num_env=4"], ["brax.num_env", "allowed", "num_envs"]),
    (["algo=brax_sac", "+brax.seed=4"], ["brax.seed", "set by the runner"]),
    (["algo=brax_ppo", "brax.num_envs=7"], ["brax.num_envs=7", "multiple"]),
    (["algo=brax_sac", "train.num_envs=4"], ["train.num_envs", "brax"]),
    (["algo=brax_sac", "resume=true"], ["resume", "cannot resume"]),
    (["logger=wandb"], ["logger='wandb'", "tensorboard"]),
])
def test_bad_brax_input_is_one_line_exit_2(args, words, capsys, tmp_path):
  assert run.main(["env=pointmaze", "steps=4000", f"out={tmp_path / 'x'}"] + args) == 2
  err = capsys.readouterr().err.strip()
  assert err.count("\n") == 0 and all(w in err for w in words), err


def test_tensorboard_log_reads_back_the_rows(tmp_path):
  rows = [{"step": s, "seconds": 1.0, "seed": seed, "goal": g, "success": 0.1 * s + seed,
           "any_success": 0.5, "return": -3.0 * s, "final_distance": 2.0, "lo_critic": s / 7}
          for s in (1, 2) for seed in (0, 1) for g in ("a", "b,1")]
  log = results.TensorBoardLog(str(tmp_path), 2)
  log.write(rows[:4])
  log.write(rows[4:])
  log.close()
  for seed in (0, 1):
    tb = results.read_tensorboard(str(tmp_path / "tensorboard" / f"seed_{seed}"))
    assert tb["eval/a/success"] == [(1, pytest.approx(0.1 + seed)), (2, pytest.approx(0.2 + seed))]
    assert tb["train/lo_critic"] == [(1, pytest.approx(1 / 7)), (2, pytest.approx(2 / 7))]
    assert tb["eval/b_1/return"] == [(1, -3.0), (2, -6.0)]
  assert "train/seconds" in tb and len(tb["train/seconds"]) == 2
