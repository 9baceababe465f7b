"""The ant tasks' own physics parts against MJX's: envs/solver.py and envs/collision.py (Push,
Fall, and Maze since env_defaults=3).

* The exact-line-search Newton solver must land where MJX's solver lands when MJX is given
  MuJoCo C's budget (100 Newton steps, 50 line-search steps), on states from random-action
  rollouts (run in MuJoCo C on the env's own model). Measured on Push's `_solver_inputs`
  (2026-12-16): `newton_solve` at the env's 16 steps 1.4e-6 relative, the f32 noise of the
  two; at 1, 2, 3 steps 0.88, 0.36, 0.049, so 1e-3 separates converged from not. (MJX's own solver at 6 steps is exact on these states; an earlier docstring's
  6e-2 for it no longer held on MJX-rollout states either: 1e-7.)
* The closed-form contacts must give the exact depth and normal of every penetrating pair, on
  random ant poses and block positions across the maze: sphere and capsule against a dense
  float64 sampling of the segment, box-box and plane-box against MJX's. Checked up to 0.05 deep:
  a contact in a stiff (solimp 0.995) simulation is millimetres deep, and past the capsule
  radius (0.08) the deepest point is no longer unique. The tolerances are f32 rounding.
"""

import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco.mjx._src import collision_driver, forward, smooth
from mujoco.mjx._src import solver as mjx_solver

import envs
import quick
from envs import collision, solver
from envs.maze import build_xml
from quick import random_inputs


@functools.lru_cache(maxsize=None)
def _solver_inputs(task):
  """The env, its mjx model and 64 states with everything the solver reads computed. The states
  end random-action rollouts of 30 control steps from `env.reset_lazy`'s starts, run in MuJoCo C
  on the env's own model: states like those MJX's step visits, without compiling an MJX rollout
  (two minutes here). Cached: both Push tests use the same states."""
  env = envs.make(task)
  m, mj = env.mjx_model, env.mj_model
  starts, actions = random_inputs(env, jax.random.PRNGKey(3), 64, 30)
  qpos0, qvel0 = np.asarray(starts.data.qpos), np.asarray(starts.data.qvel)
  data = mujoco.MjData(mj)
  qpos, qvel, ctrl = [], [], []
  for i, acts in enumerate(np.asarray(actions, np.float64)):
    mujoco.mj_resetData(mj, data)
    data.qpos[:], data.qvel[:] = qpos0[i], qvel0[i]
    for a in acts:
      data.ctrl[:] = a
      mujoco.mj_step(mj, data, nstep=env.frame_skip)
    qpos.append(data.qpos.copy()), qvel.append(data.qvel.copy()), ctrl.append(data.ctrl.copy())
  state = jax.vmap(lambda q, v, c: env._data0.replace(qpos=q, qvel=v, ctrl=c))(
      *(jnp.asarray(np.array(x), jnp.float32) for x in (qpos, qvel, ctrl)))

  def smooth_terms(d):
    with collision.patched():
      d = forward.fwd_position(m, d)
    return forward.fwd_acceleration(m, forward.fwd_actuation(m, forward.fwd_velocity(m, d)))

  return env, m, quick.jit(jax.vmap(smooth_terms))(state)


@pytest.mark.parametrize("task", ["antmaze", "antpush", "antfall"])
def test_exact_newton_matches_converged_mjx_solver(task):
  env, m, d = _solver_inputs(task)
  iters = env.config.physics.iterations
  ours = quick.jit(jax.vmap(lambda d: solver.newton_solve(m, d, iters)))(d)
  m_full = m.tree_replace({"opt.iterations": 100, "opt.ls_iterations": 50})
  full = quick.jit(jax.vmap(lambda d: mjx_solver.solve(m_full, d)))(d)
  scale = jnp.linalg.norm(full.qacc, axis=1) + 1e-3
  err = jnp.linalg.norm(ours.qacc - full.qacc, axis=1) / scale
  assert float(err.max()) < 1e-3, f"worst relative qacc error {float(err.max()):.2e}"
  force_err = jnp.abs(ours.qfrc_constraint - full.qfrc_constraint).max(axis=1) / scale
  assert float(force_err.max()) < 1e-3


@pytest.mark.parametrize("task", ["antpush"])
def test_batched_newton_finishes_the_slow_envs_alone_with_the_same_steps(task):
  """Under vmap the solver stops stepping the whole batch once at most 1/compact of it is still
  running and finishes those envs in a small batch. (On Push only: the compaction is the
  solver's own code, the same for every task, and Fall's case cost 149 s of CI; Fall's solver
  answers are checked above.) Every env must take exactly the steps it
  takes when the whole batch runs to the end (compact=1) or when it is solved alone (lax.map),
  and land on the same qacc. The states must leave a few slow envs, so that the small
  batch ran."""
  env, m, d = _solver_inputs(task)
  cap = env.config.physics.iterations
  run = lambda compact: jax.vmap(lambda d: solver._newton(solver._problem(m, d), cap, compact))
  whole, compacted = quick.jit(run(1))(d), quick.jit(run(8))(d)
  alone = quick.jit(lambda d: jax.lax.map(
      lambda x: solver._newton(solver._problem(m, x), cap, 8), d))(d)
  its = np.asarray(whole.it)
  # the small batch ran if, after some step, 1 to 64 / 8 envs were still running
  assert any(0 < (its > t).sum() <= 8 for t in range(its.max())), np.bincount(its)
  np.testing.assert_array_equal(np.asarray(compacted.it), its)
  np.testing.assert_array_equal(np.asarray(alone.it), its)
  assert bool(np.all(np.asarray(compacted.done)))
  scale = jnp.linalg.norm(whole.qacc, axis=1) + 1e-3
  for other in (compacted, alone):
    assert float((jnp.linalg.norm(other.qacc - whole.qacc, axis=1) / scale).max()) < 1e-4


def _random_poses(env, key, n):
  mj, task = env.mj_model, env.task.name
  floor = 4.0 if task == "antfall" else 0.0

  def pose(key):
    k = jax.random.split(key, 5)
    xy = jax.random.uniform(k[0], (2,), minval=-12.0, maxval=28.0)
    z = floor + jax.random.uniform(k[1], (), minval=0.0, maxval=1.2)
    quat = jax.random.normal(k[2], (4,))
    qpos = jnp.asarray(mj.qpos0).at[:3].set(jnp.append(xy, z))
    qpos = qpos.at[3:7].set(quat / jnp.linalg.norm(quat))
    qpos = qpos.at[7:15].set(jax.random.uniform(k[3], (8,), minval=-1.2, maxval=1.2))
    qpos = qpos.at[15:].add(jax.random.uniform(k[4], (mj.nq - 15,), minval=-16.0, maxval=16.0))
    return smooth.kinematics(env.mjx_model, env._data0.replace(qpos=qpos))

  return quick.jit(jax.vmap(pose))(jax.random.split(key, n))


def _segment_box_truth(d, g_seg, g_box, radius, half_len, box_half, samples=20001):
  """float64 depth and normal (box -> segment) of a capsule (half_len 0: a sphere) against a
  box, by sampling the segment densely: 28 um apart on an ankle, so the depth is exact to 1e-8."""
  pos, axis = np.float64(d.geom_xpos[g_seg]), np.float64(d.geom_xmat[g_seg])[:, 2]
  bpos, bmat = np.float64(d.geom_xpos[g_box]), np.float64(d.geom_xmat[g_box])
  pts = (pos + np.linspace(-1, 1, samples)[:, None] * axis * half_len - bpos) @ bmat
  q = np.abs(pts) - box_half
  sd = np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(1), 0)
  i = sd.argmin()
  p, qi = pts[i], q[i]
  n = np.sign(p) * np.maximum(qi, 0) if qi.max() > 0 else np.sign(p) * (qi == qi.max())
  return sd[i] - radius, bmat @ (n / np.linalg.norm(n))


@pytest.mark.parametrize("task", ["antmaze", "antpush", "antfall"])
def test_closed_form_contacts_are_exact(task):
  env = envs.make(task)
  m, mj, n = env.mjx_model, env.mj_model, 4096
  d = _random_poses(env, jax.random.PRNGKey(0), n)
  checked = {}
  for key, pairs in collision_driver._geom_groups(m).items():
    if key.types not in collision.FUNCTIONS:
      continue
    geom = jnp.asarray(np.asarray(pairs)[:, :2])
    theirs_fn = collision_driver._COLLISION_FUNC[key.types]
    ncon = theirs_fn.ncon
    assert collision.FUNCTIONS[key.types].ncon == ncon  # make_data's contact arrays must fit
    out = []
    for fn in (theirs_fn, collision.FUNCTIONS[key.types]):
      dist, _, frame = quick.jit(jax.vmap(lambda d, fn=fn: fn(m, d, key, geom)))(d)
      dist = np.asarray(dist).reshape(n, len(pairs), ncon)
      normal = np.asarray(frame)[..., 0, :].reshape(n, len(pairs), ncon, 3)
      deepest = dist.argmin(-1)[..., None]
      out.append((np.take_along_axis(dist, deepest, -1)[..., 0],
                  np.take_along_axis(normal, deepest[..., None], -2)[..., 0, :]))
    (d_mjx, n_mjx), (d_ours, n_ours) = out
    shallow = ((d_mjx < 0) & (d_mjx > -0.05)) | ((d_ours < 0) & (d_ours > -0.05))
    name = mj.geom(int(pairs[0][0])).type, mj.geom(int(pairs[0][1])).type
    checked[str(name)] = int(shallow.sum())
    if key.types[1] == 6 and key.types[0] in (2, 3):  # sphere, capsule: against the truth
      # (MJX's capsule-box is itself off by up to 6.5e-4 on these poses)
      truth = [_segment_box_truth(jax.tree.map(lambda x, b=b: x[b], d), pairs[p][0], pairs[p][1],
                                  mj.geom_size[pairs[p][0]][0],
                                  mj.geom_size[pairs[p][0]][1] if key.types[0] == 3 else 0.0,
                                  mj.geom_size[pairs[p][1]])
               for b, p in np.argwhere(shallow)]
      d_ref = np.array([t[0] for t in truth]).reshape(-1)
      n_ref = -np.array([t[1] for t in truth]).reshape(-1, 3)  # geom1 -> geom2: towards the box
      tol = 2e-5  # f32 coordinates near 28 m carry 2e-6 each
    else:  # box-box, plane-box: MJX's (exact for world-aligned boxes)
      d_ref, n_ref, tol = d_mjx[shallow], n_mjx[shallow], 1e-5
    np.testing.assert_allclose(d_ours[shallow], d_ref, atol=tol, err_msg=str(name))
    dots = np.sum(n_ours[shallow] * n_ref, axis=-1)
    assert dots.size == 0 or dots.min() > 0.9999, (name, dots.min())
  # every closed-form function the task uses was checked on penetrating pairs
  assert all(c > 0 for c in checked.values()), checked


def test_closed_form_refuses_rotating_boxes():
  env = envs.make("antpush")
  xml = build_xml(env.task, env.config.physics)
  assert 'name="wall_0"' in xml
  collision.check_supported(mujoco.MjModel.from_xml_string(xml))
  turned = mujoco.MjModel.from_xml_string(xml.replace('name="wall_0"', 'name="wall_0" euler="0 0 20"'))
  with pytest.raises(ValueError, match="'wall_0' can rotate"):
    collision.check_supported(turned)


def test_bad_solver_and_collision_names_are_refused():
  with pytest.raises(ValueError, match="solver='cg'.*allowed"):
    envs.make("antpush", solver="cg")
  with pytest.raises(ValueError, match="collision='gjk'.*allowed"):
    envs.make("antpush", collision="gjk")
  with pytest.raises(ValueError, match="solver_compact=0; allowed: an int >= 1"):
    envs.make("antpush", solver_compact=0)
