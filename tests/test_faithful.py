"""The MJX models against SPEC's reference physics in MuJoCo C (RK4, 0.02 s, every geom colliding).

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

import envs
from envs.reference import (disagreements, random_inputs, reference_model, rollout_c,
                            rollout_mjx, summary_stats)

N, STEPS = 64, 100


@pytest.fixture(scope="module", params=["antmaze", "antpush", "antfall"])
def rollouts(request):
  env = envs.make(request.param)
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
  model = reference_model(envs.make(rollouts["name"]))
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
