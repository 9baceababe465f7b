"""The trainer tests' point-maze double (tests/doubles.py) is MuJoCo's own point mass away from
the walls: its trajectory equals MuJoCo C's on the real model, and it differs where a wall
would stop the point, so a double that drifted from the model would fail here."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

import envs
from doubles import FreePointMaze


def _mujoco_c(env, qpos, qvel, actions):
  """MuJoCo C on the env's own model: qpos[:2] after each control step."""
  m = env.mj_model
  d = mujoco.MjData(m)
  d.qpos[:], d.qvel[:] = qpos, qvel
  out = []
  for a in actions:
    d.ctrl[:] = np.clip(a, -1, 1)
    for _ in range(env.frame_skip):
      mujoco.mj_step(m, d)
    out.append(d.qpos[:2].copy())
  return np.array(out), d.ncon


def test_free_point_double_equals_mujoco_away_from_walls_and_not_at_them():
  double, real = FreePointMaze(), envs.make("pointmaze")
  st = double.reset_lazy(jax.random.PRNGKey(0))
  qpos, qvel = np.asarray(st.data.qpos), np.asarray(st.data.qvel)
  def one(s, a):
    s = double.step(s, a)
    return s, s.data.qpos[:2]

  rollout = jax.jit(lambda s, a: jax.lax.scan(one, s, a)[1])
  # 6 control steps of moderate random forces towards +x, -y: it stays inside its start cell
  small = np.array(jax.random.uniform(jax.random.PRNGKey(1), (6, 2), minval=0.1, maxval=0.3))
  small[:, 1] *= -1
  want, ncon = _mujoco_c(real, qpos, qvel, small)
  assert ncon == 0
  np.testing.assert_allclose(np.asarray(rollout(st, jnp.asarray(small))), want, atol=1e-5)
  assert np.abs(want[-1] - qpos[:2]).max() > 0.3  # it moved
  # full force into the wall on -x for 2 s: MuJoCo C stops at the wall, the double does not
  push = np.tile([-1.0, 0.0], (20, 1))
  wall, _ = _mujoco_c(real, qpos, qvel, push)
  free = np.asarray(rollout(st, jnp.asarray(push)))
  assert free[-1, 0] < wall[-1, 0] - 5.0, (free[-1], wall[-1])
