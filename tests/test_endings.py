"""experiments/endings.py's MuJoCo C episodes (`--physics c` / `reference`) against the run's own
MJX evaluation, on the real point maze (test_run.py tests the rest on the runner's test double)."""


import jax
import jax.numpy as jnp
import numpy as np

from experiments import endings  # noqa: E402
from experiments import run  # noqa: E402


def test_c_episodes_follow_the_mjx_evaluation_on_the_same_model():
  """With the env's own model in MuJoCo C, the host loop (observations built from C's data, the
  policy through Trainer.policy_step, a subgoal every c steps) reproduces Trainer.eval_rollout's
  episodes from the same starts: the point mass's distance to its goal after every env step
  agrees to 1e-4 over 60 steps, and so do the observations the policy acts on (an untrained
  hierarchy, so the subgoals and actions vary)."""
  cfg = run.compose(["env=pointmaze", "algo=hiro", "eval_episodes=2",
                     "train.hidden_lo=[32,32]", "train.hidden_hi=[32,32]",
                     "env_overrides.episode_length=60"])
  env, trainer, hyper, _ = run.build(cfg)
  st = trainer.init(jax.random.PRNGKey(1), hyper)
  key, n_ep = jax.random.PRNGKey(4), 2
  record = lambda es, g: (es.info["distance"], es.obs)  # noqa: E731
  _, _, _, (dist_mjx, obs_mjx) = jax.jit(
      lambda st, k: trainer.eval_rollout(st, k, n_ep, record))(st, key)
  goals = jnp.repeat(env.eval_goals, n_ep, 0)
  starts = jax.jit(jax.vmap(trainer._reset))(jax.random.split(key, goals.shape[0]), goals)
  import mujoco
  d = mujoco.MjData(env.mj_model)
  d.qpos[:], d.qvel[:] = np.asarray(starts.data.qpos[0]), np.asarray(starts.data.qvel[0])
  np.testing.assert_array_equal(endings.c_obs(env, d, 0), np.asarray(starts.obs[0]))
  success, rec = endings.rollout_c(env, trainer, st, env.mj_model, starts, np.asarray(goals),
                                   lambda q, dist, g: {"distance": dist})
  dist_mjx = np.asarray(dist_mjx)
  assert rec["distance"].shape == dist_mjx.shape == (60, 6)
  np.testing.assert_allclose(rec["distance"], dist_mjx, atol=1e-4)
  # the policy's inputs: positions, velocities (which jump at a wall: Euler's contact
  # impulses differ by up to ~6e-4 between the two solvers), the step count's feature
  obs_mjx, nq = np.asarray(obs_mjx), env._robot_nq
  assert rec["obs"].shape == obs_mjx.shape == (60, 6, 5)
  np.testing.assert_allclose(rec["obs"][..., :nq], obs_mjx[..., :nq], atol=1e-4)
  np.testing.assert_allclose(rec["obs"][..., nq:-1], obs_mjx[..., nq:-1], atol=2e-3)
  np.testing.assert_allclose(rec["obs"][..., -1], obs_mjx[..., -1], atol=1e-6)
  np.testing.assert_array_equal(success, dist_mjx[-1] < env.config.success_radius)
  assert np.ptp(dist_mjx[-1] - dist_mjx[0]) > 0.1  # the episodes went different ways
