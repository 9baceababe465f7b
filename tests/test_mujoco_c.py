"""envs/mujoco_c.py: the `backend="mujoco_c"` physics steps the env's own model in MuJoCo C.

- Inside a jitted, vmapped rollout it gives MuJoCo C's own trajectory of the same model, the
  same starts and the same actions, up to the float32 rounding of the state between control
  steps (checked over the first control steps, before the chaos of a legged body amplifies
  that rounding).
- Over 100 random-action control steps it reads like the reference physics by the checks
  tests/test_faithful.py applies to MJX.
- An unstable step comes back as NaN, which the trainer counts as a physics blow-up.
- The trainer trains on it, and a run's metrics are the same on a rerun.
"""

import dataclasses

import jax
import mujoco
import numpy as np
import pytest

import envs
from envs import mujoco_c
from envs.reference import (REF_N, REF_STEPS, disagreements, random_inputs, reference_model,
                            rollout_c, rollout_mjx)
from test_envs import Sim, check_fall_bridge, check_push_solved, solve_push_by_pushing


@pytest.fixture(scope="module")
def push():
  return envs.make("antpush", backend="mujoco_c")


def stepped_in_c(model, states, actions, frame_skip):
  """The torso's x, y, z (qpos[:3]) after each control step of plain `mj_step` loops."""
  d = mujoco.MjData(model)
  n, steps, _ = actions.shape
  out = np.zeros((n, steps, 3))
  for i in range(n):
    mujoco.mj_resetData(model, d)
    d.qpos[:], d.qvel[:] = states.data.qpos[i], states.data.qvel[i]
    for t in range(steps):
      d.ctrl[:] = actions[i, t]
      mujoco.mj_step(model, d, nstep=frame_skip)
      out[i, t] = d.qpos[:3]
  return out


def test_steps_are_mujoco_c_on_the_env_model(push):
  states, actions = random_inputs(push, jax.random.PRNGKey(0), 8, 5)
  ours = rollout_mjx(push, states, actions)
  theirs = stepped_in_c(push.mj_model, states, np.asarray(actions, np.float64), push.frame_skip)
  np.testing.assert_allclose(ours, theirs, atol=2e-4)
  assert np.abs(ours[:, -1] - ours[:, 0]).max() > 0.05  # it sees motion, not a body at rest
  # and it is sharp: one physics step less per control step differs by far more
  short = stepped_in_c(push.mj_model, states, np.asarray(actions, np.float64), push.frame_skip - 1)
  assert np.abs(ours - short).max() > 1e-2


@pytest.mark.parametrize("name", ["antmaze", "antpush", "antfall"])
def test_reads_like_the_reference_physics(name):
  env = envs.make(name, backend="mujoco_c")
  states, actions = random_inputs(env, jax.random.PRNGKey(1), REF_N, REF_STEPS)
  ref = reference_model(env)
  c_pos = rollout_c(ref, np.asarray(states.data.qpos), np.asarray(states.data.qvel),
                    np.asarray(actions, np.float64), round(env.dt / ref.opt.timestep))
  assert disagreements(rollout_mjx(env, states, actions), c_pos) == []


def test_fall_block_bridges_the_chasm():
  """test_envs.py's block, platform and chasm checks of Fall, in C."""
  check_fall_bridge(Sim("antfall", envs.make("antfall", backend="mujoco_c")))


def test_push_solved_by_the_ant_pushing_the_block_aside(push):
  """test_envs.py's scripted solution of Push, in C: contacts and external forces act."""
  check_push_solved(*solve_push_by_pushing(Sim("antpush", push)))


def test_an_unstable_step_comes_back_as_nan(push, tmp_path, monkeypatch):
  monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT here
  step = mujoco_c.Stepper(push.mj_model, push.frame_skip)
  m = push.mj_model
  qpos = np.tile(m.qpos0, (2, 1)).astype(np.float32)
  qvel = np.zeros((2, m.nv), np.float32)
  qvel[1, 0] = 1e12  # beyond MuJoCo's mjMAXVAL: its bad-qvel warning, and a reset
  warm, time = np.zeros((2, m.nv), np.float32), np.zeros(2, np.float32)
  ctrl, xfrc = np.zeros((2, m.nu), np.float32), np.zeros((2, m.nbody, 6), np.float32)
  qpos2, qvel2, _, time2 = step(qpos, qvel, warm, time, ctrl, xfrc)
  assert np.isfinite(qpos2[0]).all() and np.isfinite(qvel2[0]).all()
  assert np.isnan(qpos2[1]).all() and np.isnan(qvel2[1]).all()
  np.testing.assert_allclose(time2, push.dt, rtol=1e-6)
  assert mujoco.mjtWarning.mjWARN_BADQVEL in mujoco_c._UNSTABLE


def test_unknown_backend_is_refused_by_name():
  with pytest.raises(ValueError, match=r"backend='warp'; allowed: 'mjx', 'mujoco_c'"):
    envs.make("pointmaze", backend="warp")


def test_reference_physics_by_name_steps_the_reference_model():
  env = envs.make("antpush", physics="reference", backend="mujoco_c")
  assert env.config.physics == dataclasses.replace(envs.REFERENCE_PHYSICS, backend="mujoco_c")
  assert env.frame_skip == 5 and env.mj_model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
  with pytest.raises(ValueError, match=r"physics='fast'; allowed: a Physics, or one of "
                                       r"\['default', 'reference'\]"):
    envs.make("antpush", physics="fast")


def test_point_mass_position_is_the_same_on_both_simulators():
  """`position` reads the point mass's fixed height from the model, not from `data.xpos`, which
  MuJoCo C does not write back into the state."""
  pos = []
  for backend in ("mjx", "mujoco_c"):
    env = envs.make("pointmaze", backend=backend)
    state = env.step(env.reset_lazy(jax.random.PRNGKey(0)), np.array([1.0, 0.0], np.float32))
    pos.append(np.asarray(env.position(state)))
  np.testing.assert_allclose(pos[0], pos[1], atol=1e-4)
  assert pos[0][2] > 0.0
