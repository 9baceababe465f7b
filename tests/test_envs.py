"""Known states, the env API, walls, blocks and the chasm, on the MJX models `envs.make` builds."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

import envs
import shared_envs
from envs.reference import REF_N, REF_STEPS, random_inputs, rollout_mjx

KEY = jax.random.PRNGKey(0)
STEPS = 50  # every rollout below has this length, so each env compiles one rollout


class Sim:
  """An env with its jitted reset, place and fixed-length rollout, compiled once per test module.

  `reset` is `env.reset_lazy`, the trainer's reset: `env.reset` adds an `mjx.forward` that
  compiles as long as a whole step does, and whose derived fields `step` recomputes anyway
  (`test_reset_is_reset_lazy_plus_forward` checks that the two give the same trajectory). For
  the same reason `place` only moves the robot. Compiled with XLA's defaults, not tests/quick.py:
  that test compares `reset` and `reset_lazy`, two programs, bit for bit, which unoptimised
  code does not give (one qvel element an ulp apart, measured)."""

  def __init__(self, name, env=None):
    # test_faithful.py's env object unless given one: see the vmap test
    self.env = env = env or shared_envs.env(name)
    self.reset = jax.jit(env.reset_lazy)

    def rollout(state, action, xfrc):
      state = state.replace(data=state.data.replace(xfrc_applied=xfrc))
      def body(s, _):
        s = env.step(s, action)
        return s, (env.position(s), s.obs)
      return jax.lax.scan(body, state, None, length=STEPS)
    self._rollout = jax.jit(rollout)

  def run(self, state, action=None, force=None, obs=False):
    """STEPS control steps with a fixed action and fixed external forces {body: (fx, fy, fz)}:
    the last state and the positions after each step (and the observations, with `obs`)."""
    xfrc = np.zeros((self.env.mj_model.nbody, 6), np.float32)
    for name, f in (force or {}).items():
      xfrc[self.env.mj_model.body(name).id, :3] = f
    action = jnp.zeros(self.env.action_size) if action is None else action
    last, (pos, observed) = self._rollout(state, action, jnp.asarray(xfrc))
    return (last, pos, observed) if obs else (last, pos)

  def place(self, state, xyz):
    """Moves the robot; the next step computes the derived quantities."""
    qpos = state.data.qpos.at[: len(xyz)].set(jnp.asarray(xyz))
    return state.replace(data=state.data.replace(qpos=qpos))


_SIMS = {}


def sim(name) -> Sim:
  if name not in _SIMS:
    _SIMS[name] = Sim(name)
  return _SIMS[name]


# --- the API -----------------------------------------------------------------------------------

@pytest.mark.parametrize("name,obs,act,goal", [
    ("antmaze", 30, 8, 2), ("antpush", 30, 8, 2), ("antfall", 30, 8, 3), ("pointmaze", 5, 2, 2)])
def test_sizes(name, obs, act, goal):
  s = sim(name)
  env = s.env
  assert (env.observation_size, env.action_size, env.goal_size) == (obs, act, goal)
  assert env.dt == pytest.approx(0.1)
  assert env.frame_skip * env.mj_model.opt.timestep == pytest.approx(0.1)
  state = s.reset(KEY)
  assert state.obs.shape == (obs,)
  assert set(state.info) >= {"goal", "distance", "success", "step"}


def test_ant_maze_steps_euler_at_a_hundredth_with_the_references_contacts():
  """Ant Maze's default physics: Euler at 0.01 s (docs/deviations.md: at 0.02 s a trained ant
  flips two to three times as often as under the reference), its contacts and joint limits
  acting with the reference's time constant (MuJoCo floors a time constant at 2 x timestep:
  the reference's 0.02 at 0.02 s acts as 0.04), solved to convergence by envs/solver.py (up
  to 16 Newton steps) with envs/collision.py's wall contacts (tests/test_physics_parts.py
  checks both on Maze); the point mass keeps 0.02 s, where it moves like the reference's."""
  from envs.reference import reference_model
  env, point = sim("antmaze").env, sim("pointmaze").env
  assert env.mj_model.opt.timestep == pytest.approx(0.01) and env.frame_skip == 10
  assert env.mj_model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
  p = env.config.physics
  assert (p.solver, p.collision, p.iterations) == ("newton_exact", "closed_form", 16)
  assert point.mj_model.opt.timestep == pytest.approx(0.02) and point.frame_skip == 5

  def acting(m):  # the time constants MuJoCo steps with: contacts (pairs or geoms), limits
    rows = [m.pair_solref[:, 0] if m.npair else m.geom_solref[:, 0], m.jnt_solref[:, 0]]
    return [np.maximum(r, 2 * m.opt.timestep) for r in rows]
  for ours, ref in zip(acting(env.mj_model), acting(reference_model(env))):
    np.testing.assert_allclose(np.unique(ours), np.unique(ref))
  np.testing.assert_allclose(np.unique(acting(env.mj_model)[0]), [0.04])


def test_unknown_names_list_what_exists():
  with pytest.raises(ValueError, match=r"unknown env 'antmase'.*'antfall', 'antmaze'"):
    envs.make("antmase")
  with pytest.raises(ValueError, match=r"unknown env override.*'control_dtt'.*allowed:.*control_dt"):
    envs.make("antmaze", control_dtt=0.1)
  with pytest.raises(ValueError, match=r"control_dt=0.05 must be a positive multiple of timestep=0.03"):
    envs.make("antmaze", control_dt=0.05, timestep=0.03)
  with pytest.raises(ValueError, match=r"integrator=3: expected str"):
    envs.make("antmaze", integrator=3)
  with pytest.raises(ValueError, match=r"multi_goal.*antmaze.*allowed for: \['antfall', 'antpush'\]"):
    envs.make("antmaze", multi_goal=True)
  with pytest.raises(ValueError, match=r"mode='test'; allowed: 'train', 'eval'"):
    envs.make("antmaze", mode="test")


def test_start_and_observation_layout():
  s = sim("antmaze")
  state = s.reset(KEY)
  qpos, qvel = state.data.qpos, state.data.qvel
  np.testing.assert_allclose(qpos[:2], 0.0, atol=0.1)  # start (0, 0), U(-0.1, 0.1) noise
  assert abs(float(qpos[2]) - 0.75) <= 0.1
  np.testing.assert_allclose(jnp.linalg.norm(qpos[3:7]), 1.0, rtol=1e-6)
  np.testing.assert_array_equal(state.obs[:15], qpos[:15])
  np.testing.assert_array_equal(state.obs[15:29], qvel[:14])
  assert float(state.obs[29]) == 0.0
  state = s.run(state)[0]
  np.testing.assert_array_equal(state.obs[:15], state.data.qpos[:15])
  np.testing.assert_array_equal(state.obs[15:29], state.data.qvel[:14])
  assert float(state.obs[29]) == pytest.approx(0.001 * STEPS)
  assert int(state.info["step"]) == STEPS


@pytest.mark.parametrize("name", ["pointmaze", "antpush"])
def test_reset_is_reset_lazy_plus_forward(name):
  """`reset` is `reset_lazy` (the trainer's and these tests' reset) plus `mjx.forward`: the same
  state vectors, obs and info, and the same trajectory, since `step` recomputes every field
  `forward` writes. Push: the block tasks step with their own solver and contacts."""
  s = sim(name)
  full, lazy = jax.jit(s.env.reset)(KEY), s.reset(KEY)
  assert float(jnp.abs(full.data.xpos).max()) > 0 and float(jnp.abs(lazy.data.xpos).max()) == 0
  for a, b in [(full.obs, lazy.obs), (full.data.qpos, lazy.data.qpos),
               (full.data.qvel, lazy.data.qvel), *zip(full.info.values(), lazy.info.values())]:
    np.testing.assert_array_equal(a, b)
  action = jax.random.uniform(KEY, (s.env.action_size,), minval=s.env.action_low,
                              maxval=s.env.action_high)
  (f_end, f_pos), (l_end, l_pos) = s.run(full, action), s.run(lazy, action)
  np.testing.assert_array_equal(f_pos, l_pos)
  np.testing.assert_array_equal(f_end.data.qpos, l_end.data.qpos)
  np.testing.assert_array_equal(f_end.data.qvel, l_end.data.qvel)


def test_fall_starts_on_the_platform():
  state = sim("antfall").reset(KEY)
  assert abs(float(state.data.qpos[2]) - 4.75) <= 0.1


def test_reward_success_and_episode_end():
  s = sim("antmaze")
  state = s.reset(KEY)
  state = state.replace(info={**state.info, "goal": jnp.array([3.0, 3.5])})
  state, _ = s.run(state)
  dist = float(jnp.linalg.norm(state.data.qpos[:2] - jnp.array([3.0, 3.5])))
  assert float(state.reward) == pytest.approx(-dist, rel=1e-5)
  assert float(state.info["distance"]) == pytest.approx(dist, rel=1e-5)
  assert bool(state.info["success"]) and dist < 5.0  # the ant barely moves from (0, 0)
  far, _ = s.run(state.replace(info={**state.info, "goal": jnp.array([16.0, 16.0])}))
  assert not bool(far.info["success"]) and float(far.reward) < -20
  assert not bool(state.done)
  ended, _ = s.run(state.replace(info={**state.info, "step": jnp.int32(500 - STEPS)}))
  assert bool(ended.done) and int(ended.info["step"]) == 500


def test_sparse_reward_is_minus_one_until_success():
  """reward="sparse": -1 outside success_radius, 0 inside; success and distance as dense."""
  env = envs.make("pointmaze", reward="sparse")
  step = jax.jit(env.step)
  state = env.reset_lazy(KEY, jnp.array([16.0, 0.0]))
  far = step(state, jnp.zeros(2))
  assert float(far.reward) == -1.0 and not bool(far.info["success"])
  near = step(state.replace(info={**state.info, "goal": jnp.array([4.0, 0.5])}), jnp.zeros(2))
  assert 4.0 < float(near.info["distance"]) < 5.0 and bool(near.info["success"])
  assert float(near.reward) == 0.0
  with pytest.raises(ValueError, match=r"reward='shaped'; allowed: 'dense', 'sparse'"):
    envs.make("pointmaze", reward="shaped")


def test_goals_and_start_noise_resampled_every_reset():
  s = sim("antmaze")
  states = jax.vmap(s.reset)(jax.random.split(KEY, 64))
  goals = np.asarray(states.info["goal"])
  assert len(np.unique(goals[:, 0])) == 64
  assert goals.min() >= -4 and goals.max() <= 20  # uniform in [-4, 20]^2
  assert goals[:, 0].std() > 5 and goals[:, 1].std() > 5
  assert len(np.unique(np.asarray(states.data.qpos[:, 7]))) == 64
  assert len(np.unique(np.asarray(states.data.qvel[:, 0]))) == 64
  pstates = jax.vmap(sim("antpush").reset)(jax.random.split(KEY, 4))
  np.testing.assert_array_equal(pstates.info["goal"], np.tile([0.0, 19.0], (4, 1)))
  assert len(np.unique(np.asarray(pstates.data.qpos[:, 0]))) == 4
  np.testing.assert_array_equal(pstates.data.qpos[:, -2:], 0.0)  # the block starts exactly


def test_eval_mode_and_multi_goals():
  env = envs.make("antmaze", mode="eval")
  assert env.eval_goal_names == ("16,0", "16,16", "0,16")
  goals = np.asarray(jax.vmap(env.sample_goal)(jax.random.split(KEY, 32)))
  assert {tuple(g) for g in goals} == {(16.0, 0.0), (16.0, 16.0), (0.0, 16.0)}
  fall = envs.make("antfall", mode="eval")
  np.testing.assert_array_equal(fall.sample_goal(KEY), [0.0, 27.0, 4.5])
  multi = envs.make("antfall", multi_goal=True)
  g = np.asarray(jax.vmap(multi.sample_goal)(jax.random.split(KEY, 16)))
  assert g.std(0).min() > 1 and (g >= [-4, -4, 0]).all() and (g <= [12, 28, 5]).all()


def test_actions_are_clipped_to_the_control_range():
  s = sim("antmaze")
  state = s.reset(KEY)
  a, _ = s.run(state, action=jnp.full(8, 300.0, jnp.float32))  # strong-typed: no recompile
  b, _ = s.run(state, action=jnp.full(8, 30.0, jnp.float32))
  np.testing.assert_array_equal(a.data.ctrl, jnp.full(8, 30.0))
  np.testing.assert_allclose(a.data.qpos, b.data.qpos)


# --- walls, block, chasm -------------------------------------------------------------------------

@pytest.mark.parametrize("start,force,axis,wall", [
    ((8.0, 0.0), (0.0, 12.0, 0.0), 1, 4.0),  # the U's inner wall (its y = 4 face)
    ((-1.0, 0.0), (-12.0, 0.0, 0.0), 0, -4.0),  # the outer wall behind the start
    ((16.0, 8.0), (12.0, 0.0, 0.0), 0, 20.0),  # the outer wall at x = 20
])
def test_walls_hold_the_ant(start, force, axis, wall):
  s = sim("antmaze")
  state = s.place(s.reset(KEY), start)
  # 12 N on a 0.9 kg ant for 5 s rams it into the wall at several body lengths per second.
  final, pos = s.run(state, force={"torso": force})
  sign = np.sign(force[axis])
  depth = np.asarray(pos[:, axis]) * sign - wall * sign  # torso centre past the wall face
  assert depth.max() > -1.3  # it did reach the wall (only legs can be in between)
  # The centre never enters the wall cell; the sphere (r 0.25) sinks at most 0.15 into it while
  # it is rammed (MuJoCo contacts are soft) and rests no deeper than 0.05.
  assert depth.max() < -0.25 + 0.15
  assert depth[-10:].max() < -0.25 + 0.05
  assert np.isfinite(np.asarray(final.data.qpos)).all()


def test_walls_hold_the_point_mass():
  s = sim("pointmaze")
  state = s.place(s.reset(KEY), [8.0, 0.0])
  # Full speed (10 units/s) into the inner wall, then into the outer one; same bounds as the ant.
  _, pos = s.run(state, action=jnp.array([0.0, 1.0]))
  assert float(pos[:, 1].max()) < 4.0 - 0.5 + 0.15 and float(pos[-10:, 1].max()) < 4.0 - 0.5 + 0.05
  _, pos = s.run(state, action=jnp.array([1.0, 0.0]))
  assert float(pos[-1, 0]) > 18.0
  assert float(pos[:, 0].max()) < 20 - 0.5 + 0.15 and float(pos[-10:, 0].max()) < 20 - 0.5 + 0.05


def test_push_block_moves_only_when_pushed():
  s = sim("antpush")
  state = s.reset(KEY)
  # Left alone it only settles out of the contact margin (0.02) with the wall corners it is
  # flush with, as in MuJoCo C; an ant moving by itself away from it does not move it either.
  still, _ = s.run(state)
  np.testing.assert_allclose(still.data.qpos[-2:], 0.0, atol=0.03)
  random = jax.random.uniform(KEY, (8,), minval=-30, maxval=30)
  wiggle, _ = s.run(state, action=random)
  np.testing.assert_allclose(wiggle.data.qpos[-2:], still.data.qpos[-2:], atol=1e-3)
  # Ant just below the block (which spans y in [4, 12]); pushed in +y it shoves the block on.
  near = s.place(state, [0.0, 2.5])
  pushed, _ = s.run(near, force={"torso": (0.0, 12.0, 0.0)})
  assert float(pushed.data.qpos[-1]) > 1.0  # the block's y slide
  assert abs(float(pushed.data.qpos[-2])) < 0.5  # hardly any x motion


def solve_push_by_pushing(s: Sim):
  """Push's solution, the ant's body doing the pushing (a 12 N force on its torso standing in for
  a gait): from the block's left (-7, 8) it shoves the block right, into the cell at (8, 8), then
  from (0, 6) walks up the corridor the block had closed. Returns the block's x, y slides after
  the shove and the torso's x, y, z at the end. The same walk up, with the block left in place,
  shoves the block up into the corridor instead (Push's trap): returns where that ant ends too."""
  torso = lambda f: {"torso": f}
  state = s.reset(KEY)
  shoved = s.place(state, [-7.0, 8.0])
  for _ in range(3):  # 15 s
    shoved, _ = s.run(shoved, force=torso((12.0, 0.0, 0.0)))
  block = np.asarray(shoved.data.qpos[-2:])
  up, trapped = s.place(shoved, [0.0, 6.0]), s.place(state, [0.0, 2.5])
  for _ in range(2):  # 10 s
    up, pos = s.run(up, force=torso((0.0, 12.0, 0.0)))
    trapped, pos_trapped = s.run(trapped, force=torso((0.0, 12.0, 0.0)))
  return block, np.asarray(pos[-1]), np.asarray(pos_trapped[-1])


def check_push_solved(block, end, trapped):
  assert 7.5 < block[0] < 8.3 and abs(block[1]) < 0.3  # the block slid to the wall at x 12
  assert np.linalg.norm(end[:2] - np.array([0.0, 19.0])) < 5.0  # Push's success at (0, 19)
  # held behind the block it pushed up the corridor (its slide ends with the lower face at
  # y 12), short of where Push's success begins (y 14)
  assert trapped[1] < 14.0 and np.linalg.norm(trapped[:2] - np.array([0.0, 19.0])) > 5.0


def test_push_solved_by_the_ant_pushing_the_block_aside():
  check_push_solved(*solve_push_by_pushing(sim("antpush")))


def test_fall_block_bridges_the_chasm():
  check_fall_bridge(sim("antfall"))


def check_fall_bridge(s: Sim):
  """Fall's block, shoved into the chasm, becomes a bridge the ant stands on; the platform holds
  the ant where there is one."""
  state = s.reset(KEY)
  # Shove the block (not the ant) in +y: it slides to its limit over the chasm ...
  shoved, _ = s.run(state, force={"block": (0.0, 2.0, 0.0)})
  assert float(shoved.data.qpos[-2]) == pytest.approx(8.0, abs=0.2)
  # ... and once let go, drops by 4: its top is now level with the platform (z 4).
  final, _ = s.run(shoved)
  block_y, block_z = (float(v) for v in final.data.qpos[-2:])
  assert block_y == pytest.approx(8.0, abs=0.2)
  assert block_z == pytest.approx(-4.0, abs=0.05)
  # Pushed gently, or not at all, it stays on the platform.
  for force in (None, {"block": (0.0, 0.05, 0.0)}):
    kept, _ = s.run(state, force=force)
    assert abs(float(kept.data.qpos[-2])) < 0.05 and abs(float(kept.data.qpos[-1])) < 0.05
  _, pos = s.run(s.place(final, [8.0, 16.0, 4.75]))  # an ant on the bridge stands on it
  assert float(pos[:, 2].min()) > 4.3 and float(pos[:, 2].max()) < 5.0
  _, pos = s.run(s.place(state, [0.0, 16.0, 4.75]))  # without the block, it falls to the floor
  assert float(pos[-1, 2]) < 1.0
  # And on the platform it does not, nor does it bounce: reset noise starts it at most at 4.85,
  # and an under-converged contact solve (4 Newton iterations) threw this ant up to z 8.4.
  _, pos = s.run(state)
  assert float(pos[:, 2].min()) > 4.3 and float(pos[:, 2].max()) < 5.0


def test_vmap_matches_single_envs():
  """A vmapped rollout against each env stepped alone, after the first step. The vmapped rollout
  is test_faithful.py's: `envs.reference.rollout_mjx` from its 64 random starts and actions, on
  the same env object (conftest.py runs both files in one worker), so its compiled program is
  shared; each env alone is the first step of this module's compiled rollout. (A vmapped step of
  its own cost this test over a minute of compiling.)"""
  s = sim("antmaze")
  states, actions = random_inputs(s.env, jax.random.PRNGKey(1), REF_N, REF_STEPS)
  pos, obs = rollout_mjx(s.env, states, actions, obs=True)
  for i in range(3):
    start = jax.tree.map(lambda x: x[i], states)
    _, one_pos, one_obs = s.run(start, actions[i, 0], obs=True)
    np.testing.assert_allclose(obs[i, 0], one_obs[0], rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(pos[i, 0], one_pos[0], rtol=1e-4, atol=1e-5)
  assert not np.allclose(obs[0, 0], obs[1, 0])  # different envs
