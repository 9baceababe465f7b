"""TD3 losses against hand-computed values; the ring buffer's wrap-around and sampling."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hirl_jax import buffer as rb
from hirl_jax import td3


def test_td_target_by_hand():
  y = td3.td_target(jnp.array([1.0, -2.0]), jnp.array([1.0, 0.0]), jnp.array([3.0, 5.0]),
                    jnp.array([2.0, 7.0]), 0.9)
  np.testing.assert_allclose(y, [1.0 + 0.9 * 2.0, -2.0])  # min(3, 2); terminal: no bootstrap


def test_critic_losses_by_hand():
  q1, q2, y = jnp.array([1.0, 4.0]), jnp.array([0.0, 2.0]), jnp.array([2.0, 2.0])
  # mse: mean(0.5 d1^2 + 0.5 d2^2) with d1 = (-1, 2), d2 = (-2, 0): (0.5 + 2 + 2 + 0) / 2
  assert float(td3.critic_loss(q1, q2, y, "mse")) == pytest.approx(2.25)
  # huber (delta 1): |d| <= 1: d^2 / 2, else |d| - 1/2: (0.5 + 1.5 + 1.5 + 0) / 2
  assert float(td3.critic_loss(q1, q2, y, "huber")) == pytest.approx(1.75)
  with pytest.raises(ValueError, match="kind='l1'; allowed: 'mse', 'huber'"):
    td3.critic_loss(q1, q2, y, "l1")
  # The target is held fixed: no gradient flows into y.
  g = jax.grad(lambda t: td3.critic_loss(q1, q2, t, "mse"))(y)
  np.testing.assert_array_equal(g, 0.0)


def test_actor_loss_and_soft_update_by_hand():
  assert float(td3.actor_loss(jnp.array([1.0, 3.0]))) == -2.0
  new = td3.soft_update({"w": jnp.array([0.0, 10.0])}, {"w": jnp.array([10.0, 0.0])}, 0.1)
  np.testing.assert_allclose(new["w"], [1.0, 9.0])


def test_target_policy_noise_is_clipped_then_action_clipped():
  key = jax.random.PRNGKey(0)
  mean = jnp.zeros((10000, 2))
  a = td3.target_policy_action(mean, key, 0.2, 0.5, -jnp.ones(2), jnp.ones(2))
  assert float(jnp.abs(a).max()) == pytest.approx(0.5)
  assert float(a.std()) == pytest.approx(0.2, rel=0.05)
  edge = td3.target_policy_action(jnp.full((100, 2), 0.9), key, 0.2, 0.5, -jnp.ones(2), jnp.ones(2))
  assert float(edge.max()) <= 1.0


def test_networks_shapes_and_bounds():
  key = jax.random.PRNGKey(0)
  low, high = jnp.array([-30.0, -1.0]), jnp.array([30.0, 1.0])
  actor = td3.Actor(2)
  p = actor.init(key, jnp.zeros(5), low, high)
  a = actor.apply(p, 100 * jax.random.normal(key, (64, 5)), low, high)
  assert a.shape == (64, 2) and bool((a >= low).all() and (a <= high).all())
  critic = td3.TwinCritic()
  cp = critic.init(key, jnp.zeros(5), jnp.zeros(2))
  q1, q2 = critic.apply(cp, jnp.ones((7, 5)), jnp.ones((7, 2)))
  assert q1.shape == q2.shape == (7,) and not np.allclose(q1, q2)
  assert [l.shape for l in jax.tree.leaves(cp["params"]["q1"])].count((300, 300)) == 1


def _buf(capacity):
  return rb.buffer_init({"x": jnp.zeros(()), "v": jnp.zeros(3)}, capacity)


def test_buffer_wraps_around():
  buf = _buf(5)
  for start in (0, 3, 6):  # items 0..2, 3..5, 6..8: the last write wraps twice
    n = 3
    buf = rb.buffer_add(buf, {"x": jnp.arange(start, start + n, dtype=float),
                              "v": jnp.ones((n, 3))})
  # 9 items through 5 slots: rows hold 5, 6, 7, 8, 4 -> [5 6 7 8 4]
  np.testing.assert_array_equal(buf.data["x"], [5, 6, 7, 8, 4])
  assert int(buf.ptr) == 9 % 5 and int(buf.size) == 5
  with pytest.raises(ValueError, match="exceeds the capacity 5"):
    rb.buffer_add(buf, {"x": jnp.zeros(6), "v": jnp.zeros((6, 3))})


def test_buffer_never_samples_an_empty_slot():
  buf = rb.buffer_add(_buf(1000), {"x": jnp.arange(1, 8, dtype=float), "v": jnp.ones((7, 3))})
  got = rb.buffer_sample(buf, jax.random.PRNGKey(0), 5000)["x"]
  assert set(np.unique(np.asarray(got))) == set(range(1, 8))  # all filled rows, no empty 0


def test_buffer_recent_window():
  buf = rb.buffer_add(_buf(6), {"x": jnp.arange(4, dtype=float), "v": jnp.ones((4, 3))})
  buf = rb.buffer_add(buf, {"x": jnp.arange(4, 8, dtype=float), "v": jnp.ones((4, 3))})
  got = rb.buffer_sample_recent(buf, jax.random.PRNGKey(1), 2000, window=3)["x"]
  assert set(np.unique(np.asarray(got))) == {5.0, 6.0, 7.0}  # the 3 newest, across the wrap
