"""The MJX models against the reference physics in MuJoCo C (RK4, 0.02 s, every geom colliding).

Both simulators get the same 64 start states (drawn by `env.reset`) and the same uniform random
action sequences, 100 control steps each: what the warm-up and early training see. Trajectories
of two integrators of a chaotic legged system part after a few steps, so agreement is judged on
distributions:

* two-sample Kolmogorov-Smirnov tests at the 1 % level of the torso's xy displacement after 100
  steps, of the xy path length it travelled (the sum of its per-step moves), and of its height at
  step 100. The path length is what makes the check sharp: half-strength motors or half the
  friction, both easy mistakes when porting an ant, shift it at p < 0.001 (the negative controls
  below must fail the same check), while MJX vs the reference gives p ~ 0.9 on Maze;
* the mean torso height over all steps within HEIGHT_TOL = 0.03. Semi-implicit Euler sits the
  ant slightly higher than RK4 (measured: +0.007 on Maze, +0.003 on Fall, +0.006 on Push, whose
  block makes every contact stiffer, solimp 0.995); MJX with RK4 matches to 0.002. The bias is
  statistically clear on Maze (KS p = 0.001 on per-rollout means), so this is a stated physical
  tolerance, not a statistical one: 0.03 is 5 % of the torso height and 3 % of the 15-D goal
  space's z range (+-0.5). Height alone is weak evidence: a 50 % heavier ant moves the mean
  height by only 0.006.
"""

import jax
import numpy as np
import pytest
from scipy import stats

import shared_envs
from envs.reference import (ALPHA, REF_N, REF_STEPS, disagreements, place, random_inputs,
                            reference_model, rollout_c, rollout_mjx, summary_stats)

N, STEPS = REF_N, REF_STEPS


# One env object per task, shared with test_envs.py (one worker: conftest.py), so that every
# fixture here and test_envs.py's vmap test share its compiled rollout.
_env = shared_envs.env


@pytest.fixture(scope="module", params=["antmaze", "antpush", "antfall"])
def rollouts(request):
  env = _env(request.param)
  states, actions = random_inputs(env, jax.random.PRNGKey(1), N, STEPS)
  qpos, qvel = np.asarray(states.data.qpos), np.asarray(states.data.qvel)
  actions = np.asarray(actions, dtype=np.float64)
  ref = reference_model(env)
  skip = round(env.dt / ref.opt.timestep)
  return {"name": request.param, "mjx": rollout_mjx(env, states, actions),
          "ref": rollout_c(ref, qpos, qvel, actions, skip), "model": ref,
          "inputs": (qpos, qvel, actions, skip), "env": env, "states": states}


def test_mjx_model_matches_reference(rollouts):
  assert disagreements(rollouts["mjx"], rollouts["ref"]) == [], rollouts["name"]


def test_ant_moved_and_stayed_up(rollouts):
  """Guards the comparison against a trivial pass: the ant moves and does not sink or fly off."""
  s = summary_stats(rollouts["mjx"])
  assert s["displacement"].mean() > 0.3
  floor = 4.0 if rollouts["name"] == "antfall" else 0.0
  assert 0.4 < s["mean height"] - floor < 0.75


@pytest.mark.parametrize("bug", ["half-strength motors", "half friction"])
def test_check_rejects_wrong_physics(rollouts, bug):
  """Negative controls: the reference itself, built wrong, must fail the same check."""
  qpos, qvel, actions, skip = rollouts["inputs"]
  model = reference_model(_env(rollouts["name"]))
  if bug == "half-strength motors":
    model.actuator_gear[:, 0] *= 0.5
  else:
    model.geom_friction[:, 0] *= 0.5
  wrong = rollout_c(model, qpos, qvel, actions, skip)
  assert disagreements(wrong, rollouts["ref"]) != []


def test_standing_ant_does_not_jump(rollouts):
  """With zero actions from the same 64 starts, no MJX ant rises more than RISE_TOL above the
  highest rise of any reference ant (0.17-0.21; the reset noise lets it spring up a little).

  An under-converged contact solve throws a rare ant up instead: with Push and Fall's stiff
  contacts and 6 Newton iterations, one start of 64 rose 0.93-0.95 (7 iterations and more: 0.25-
  0.28, Maze with 3: 0.29). Random actions hide it (the largest rises there look alike), and the
  distribution tests above miss one rollout in 64.
  """
  RISE_TOL = 0.2
  qpos, qvel, actions, skip = rollouts["inputs"]
  zero = np.zeros_like(actions)
  mjx_pos = rollout_mjx(rollouts["env"], rollouts["states"], zero.astype(np.float32))
  ref_pos = rollout_c(rollouts["model"], qpos, qvel, zero, skip)
  mjx_rise, ref_rise = (float((pos[:, :, 2].max(axis=1) - qpos[:, 2]).max())
                        for pos in (mjx_pos, ref_pos))
  assert mjx_rise < ref_rise + RISE_TOL, (rollouts["name"], mjx_rise, ref_rise)


# Starts next to what the simplified contacts replace (docs/deviations.md: planes for the outer
# walls, merged inner wall cells, only torso and ankles colliding, closed-form boxes), each
# with a 4 m/s push towards it, so that every reference ant hits it within its first steps:
# (torso xy, push direction), 16 rollouts each. The start cell is centred at (0, 0) and cells
# are 8 wide, so faces lie at +-4 around a cell centre; 3.0 leaves the feet (0.8 out) 0.2 away.
WALL_STARTS = {
    "antmaze": [((-3.0, 0.0), (-1, 0)),  # outer wall x = -4 (a plane in MJX)
                ((-3.0, -3.0), (-1, -1)),  # the outer corner (-4, -4): two planes
                ((0.0, 3.0), (0, 1)),  # the inner wall's face y = 4 (merged cells)
                ((13.0, 3.0), (-1, 1))],  # the inner wall's convex corner (12, 4)
    "antpush": [((0.0, 3.0), (0, 1)),  # the block's face y = 4
                ((-3.0, 3.0), (1, 1)),  # the block's corner (-4, 4)
                ((3.0, 0.0), (1, 0)),  # the inner wall's face x = 4
                ((3.0, -3.0), (1, -1))],  # inner wall and outer wall: the corner (4, -4)
    "antfall": [((8.0, 3.0), (0, 1)),  # the block's face y = 4, on the platform
                ((3.0, 8.0), (1, 0)),  # the block's face x = 4
                ((11.0, 0.0), (1, 0)),  # outer wall x = 12
                ((-3.0, -3.0), (-1, -1))],  # the outer corner (-4, -4)
}
PUSH_SPEED = 4.0


@pytest.fixture(scope="module", params=["antmaze", "antpush", "antfall"])
def wall_rollouts(request):
  env = _env(request.param)
  starts = WALL_STARTS[request.param]
  dirs = np.array([np.array(d, float) / np.linalg.norm(d) for _, d in starts])
  states, actions = random_inputs(env, jax.random.PRNGKey(2), N, STEPS)
  states = place(states, [xy for xy, _ in starts], PUSH_SPEED * dirs)
  qpos, qvel = np.asarray(states.data.qpos), np.asarray(states.data.qvel)
  acts = np.asarray(actions, dtype=np.float64)
  ref = reference_model(env)
  skip = round(env.dt / ref.opt.timestep)
  c_pos, touched = rollout_c(ref, qpos, qvel, acts, skip, touching=("wall_", "block"))
  return {"name": request.param, "mjx": rollout_mjx(env, states, actions), "ref": c_pos,
          "touched": touched, "inputs": (qpos, qvel, acts, skip),
          "dirs": dirs[np.arange(N) % len(starts)]}


def _push_in_depth(pos, qpos, dirs):
  """How far each torso got along its push direction: max over steps of its displacement."""
  return ((pos[:, :, :2] - qpos[:, None, :2]) * dirs[:, None]).sum(-1).max(1)


def _wall_disagreements(pos, ref, r):
  out = disagreements(pos, ref)
  qpos = r["inputs"][0]
  p = stats.ks_2samp(_push_in_depth(pos, qpos, r["dirs"]),
                     _push_in_depth(ref, qpos, r["dirs"])).pvalue
  return out + ([f"push-in depth: KS p={p:.4f}"] if p < ALPHA else [])


def test_mjx_matches_reference_against_walls_and_block(wall_rollouts):
  """The distribution checks above, plus the push-in depth, on rollouts that start against
  walls, corners and the block. Measured: p >= 0.3 on every statistic on all three tasks."""
  r = wall_rollouts
  assert (r["touched"] > 0).mean() >= 0.9, r["touched"]  # the reference ants did hit them
  assert _wall_disagreements(r["mjx"], r["ref"], r) == [], r["name"]


def test_wall_check_rejects_missing_walls(wall_rollouts):
  """Negative control: the reference with its walls and block not colliding fails the same
  check (measured: path length p < 1e-4, push-in depth p < 1e-19)."""
  r = wall_rollouts
  qpos, qvel, acts, skip = r["inputs"]
  model = reference_model(_env(r["name"]))
  ids = [g for g in range(model.ngeom) if model.geom(g).name.startswith(("wall_", "block"))]
  model.geom_contype[ids] = 0
  model.geom_conaffinity[ids] = 0
  assert _wall_disagreements(rollout_c(model, qpos, qvel, acts, skip), r["ref"], r) != []
