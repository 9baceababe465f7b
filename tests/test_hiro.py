"""HIRO's goal transition, intrinsic reward and off-policy correction, on constructed cases."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hirl_jax import hiro

DIMS = np.arange(2)
LIM = np.array([10.0, 10.0], np.float32)


def test_goal_transition_and_intrinsic_reward_by_hand():
  s, g, s2 = jnp.array([1.0, 2.0, 9.0]), jnp.array([3.0, -1.0]), jnp.array([2.0, 0.0, 5.0])
  np.testing.assert_allclose(hiro.goal_transition(s, g, s2, DIMS), [2.0, 1.0])  # s + g - s'
  assert float(hiro.intrinsic_reward(s, g, s2, DIMS)) == pytest.approx(-np.sqrt(5.0))
  # Reaching the target s + g exactly: zero reward.
  assert float(hiro.intrinsic_reward(s, g, jnp.array([4.0, 1.0, 0.0]), DIMS)) == 0.0


def test_goal_sequence_matches_iterated_transition():
  key = jax.random.PRNGKey(0)
  states = jax.random.normal(key, (6, 4))
  g = jnp.array([0.5, -2.0])
  seq = hiro.goal_sequence(g, states, DIMS)
  it = [g]
  for i in range(5):
    it.append(hiro.goal_transition(states[i], it[-1], states[i + 1], DIMS))
  np.testing.assert_allclose(seq, jnp.stack(it), rtol=1e-5, atol=1e-6)


def test_low_level_input_zeroes_own_xy():
  x = hiro.low_level_input(jnp.array([5.0, 6.0, 7.0]), jnp.array([1.0, 2.0]))
  np.testing.assert_array_equal(x, [0.0, 0.0, 7.0, 1.0, 2.0])


def test_goal_spaces():
  dims, lim = hiro.goal_space("full", 2)
  assert len(dims) == 15 and lim[2] == 0.5 and lim[8] == 0.3
  dims, lim = hiro.goal_space("xy", 3)
  np.testing.assert_array_equal(lim, [10, 10, 0.5])
  with pytest.raises(ValueError, match="goal_space='abc'; allowed: 'full', 'xy'"):
    hiro.goal_space("abc", 2)


def _policy(W):
  """A linear low-level policy of the subgoal part of its input (obs 3, goal 2 -> action 2)."""
  return lambda x: x[..., 3:] @ W


def _trajectory(key, c=10):
  states = jnp.cumsum(jax.random.normal(key, (4, c + 1, 3)), axis=1)  # batch of 4
  return states


def test_correction_keeps_goal_that_generated_the_actions():
  key = jax.random.PRNGKey(1)
  W = jnp.array([[1.0, 0.5], [-0.3, 2.0]])
  pi = _policy(W)
  states = _trajectory(key)
  g = jnp.array([[1.0, 2.0], [-3.0, 0.5], [4.0, 4.0], [0.0, -6.0]])
  goals = hiro.goal_sequence(g, states[:, :-1], DIMS)
  actions = pi(hiro.low_level_input(states[:, :-1], goals))  # exactly pi_lo's actions for g
  got = hiro.off_policy_correction(jax.random.PRNGKey(2), g, states, actions, pi, DIMS, LIM)
  np.testing.assert_array_equal(got, g)


def test_correction_picks_the_known_best_candidate():
  key = jax.random.PRNGKey(3)
  W = jnp.array([[1.0, 0.0], [0.0, 1.0]])
  pi = _policy(W)
  states = _trajectory(key)
  reached = states[:, -1, :2] - states[:, 0, :2]  # candidate 1: s_{t+c} - s_t
  goals = hiro.goal_sequence(reached, states[:, :-1], DIMS)
  actions = pi(hiro.low_level_input(states[:, :-1], goals))
  stale = jnp.full((4, 2), 9.0)  # the stored goal no longer explains the actions
  cands = hiro.correction_candidates(jax.random.PRNGKey(4), stale, states[:, 0], states[:, -1],
                                     DIMS, LIM)
  assert cands.shape == (4, 10, 2)
  scores = hiro.correction_scores(cands, states[:, :-1], actions, pi, DIMS)
  assert (np.asarray(jnp.argmax(scores, -1)) == 1).all()
  np.testing.assert_allclose(scores[:, 1], 0.0, atol=1e-4)
  got = hiro.off_policy_correction(jax.random.PRNGKey(4), stale, states, actions, pi, DIMS, LIM)
  np.testing.assert_allclose(got, jnp.clip(reached, -LIM, LIM), rtol=1e-6)


def test_candidates_clipped_and_spread():
  key = jax.random.PRNGKey(5)
  s0, s1 = jnp.zeros((2000, 3)), jnp.full((2000, 3), 9.0)
  c = hiro.correction_candidates(key, jnp.full((2000, 2), 50.0), s0, s1, DIMS, LIM)
  assert float(jnp.abs(c).max()) <= 10.0
  np.testing.assert_array_equal(c[:, 0], 10.0)  # the original, clipped
  np.testing.assert_array_equal(c[:, 1], 9.0)  # s_{t+c} - s_t
  draws = np.asarray(c[:, 2:, 0]).ravel()
  # N(9, 5^2) clipped at 10: the median stays at 9, and the lower spread is sigma = 5.
  assert np.median(draws) == pytest.approx(9.0, abs=0.2)
  assert 9.0 - np.percentile(draws, 15.87) == pytest.approx(5.0, rel=0.05)


def test_fewer_random_candidates_keep_the_two_fixed_ones():
  """n_random sets the random draws only: the stored goal and s_{t+c} - s_t stay candidates 0
  and 1, and with no draws the correction still picks s_{t+c} - s_t when it explains the actions."""
  states = _trajectory(jax.random.PRNGKey(3))
  pi = _policy(jnp.eye(2))
  reached = states[:, -1, :2] - states[:, 0, :2]
  actions = pi(hiro.low_level_input(states[:, :-1],
                                    hiro.goal_sequence(reached, states[:, :-1], DIMS)))
  stale = jnp.full((4, 2), 9.0)
  for n in (0, 3):
    c = hiro.correction_candidates(jax.random.PRNGKey(4), stale, states[:, 0], states[:, -1],
                                   DIMS, LIM, n)
    assert c.shape == (4, 2 + n, 2)
    np.testing.assert_array_equal(c[:, 0], 9.0)
    np.testing.assert_allclose(c[:, 1], jnp.clip(reached, -LIM, LIM))
  got = hiro.off_policy_correction(jax.random.PRNGKey(4), stale, states, actions, pi, DIMS, LIM,
                                   n_random=0)
  np.testing.assert_allclose(got, jnp.clip(reached, -LIM, LIM), rtol=1e-6)


def test_correction_uses_one_batched_policy_call():
  calls = []
  def pi(x):
    calls.append(x.shape)
    return x[..., 3:]
  states = _trajectory(jax.random.PRNGKey(6))
  jax.jit(lambda st: hiro.off_policy_correction(
      jax.random.PRNGKey(0), jnp.zeros((4, 2)), st, jnp.zeros((4, 10, 2)), pi, DIMS, LIM))(states)
  assert calls == [(4, 10, 10, 5)]  # batch x candidates x steps, once


def test_shared_first_layer_scores_and_relabels_as_the_built_inputs():
  """`FirstLayerSplit` (the trainer's `shared_first_layer`): per-step plus per-candidate parts of
  the first layer give the scores and the relabeled goals of the materialised (B, K, c, obs + G)
  inputs, on a real 300-300 actor with 15-D goals, states far from zero and a goal dim (0) that
  the low level's input zeroes in its state part."""
  from hirl_jax.learner import TD3Hyper, TD3Nets, td3_init
  nets = TD3Nets(45, 8, (-30.0,) * 8, (30.0,) * 8)
  actor = td3_init(nets, jax.random.PRNGKey(0), TD3Hyper()).actor
  dims, lim = np.arange(15), hiro.GOAL_LIMITS_15D
  k = jax.random.split(jax.random.PRNGKey(1), 4)
  states = 5.0 + 3.0 * jax.random.normal(k[0], (64, 11, 30))
  actions = 30.0 * jnp.tanh(jax.random.normal(k[1], (64, 10, 8)))
  g = jax.random.normal(k[2], (64, 15)) * lim
  cands = hiro.correction_candidates(k[3], g, states[:, 0], states[:, -1], dims, lim)
  built = lambda x: nets.act(actor, x)
  split = nets.act_split(actor)
  want = hiro.correction_scores(cands, states[:, :-1], actions, built, dims)
  got = hiro.correction_scores(cands, states[:, :-1], actions, split, dims)
  np.testing.assert_allclose(got, want, rtol=2e-6)
  assert float(jnp.std(want)) > 100.0  # the candidates' scores differ: the check has teeth
  # the first layer itself, against the built inputs times the kernel
  pre = hiro.correction_first_layer(cands, states[:, :-1], split, dims)
  ref = hiro.correction_inputs(cands, states[:, :-1], dims) @ split.kernel + split.bias
  np.testing.assert_allclose(pre, ref, rtol=1e-5, atol=1e-4)
  np.testing.assert_allclose(split.rest(ref), built(hiro.correction_inputs(cands, states[:, :-1],
                                                                            dims)), rtol=1e-5,
                             atol=1e-4)
  np.testing.assert_array_equal(
      hiro.off_policy_correction(k[3], g, states, actions, split, dims, lim),
      hiro.off_policy_correction(k[3], g, states, actions, built, dims, lim))
