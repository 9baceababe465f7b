"""TD3 (Fujimoto et al., 2018) as pure functions, plus the 300-300 networks of docs/tasks.md §2.

Each loss is a function of arrays and params that other JAX code can import and call.
"""

from __future__ import annotations

import math
from typing import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
import optax


class MLP(nn.Module):
  hidden: Sequence[int] = (300, 300)
  out: int = 1

  @nn.compact
  def __call__(self, x):
    for h in self.hidden:
      x = nn.relu(nn.Dense(h)(x))
    return nn.Dense(self.out)(x)


class Actor(nn.Module):
  """Deterministic policy pi(s) = low + (tanh(f(s)) + 1) (high - low) / 2."""

  action_size: int
  hidden: Sequence[int] = (300, 300)

  @nn.compact
  def __call__(self, obs, low, high):
    return _to_box(MLP(self.hidden, self.action_size)(obs), low, high)


def _to_box(f, low, high):
  """The actor's output layer: low + (tanh(f) + 1) (high - low) / 2."""
  return low + (jnp.tanh(f) + 1.0) * 0.5 * (high - low)


def actor_first_layer(params) -> tuple[jax.Array, jax.Array]:
  """The actor's first layer (kernel (in, hidden[0]), bias (hidden[0],)): `Actor.apply` computes
  its pre-activation as x @ kernel + bias."""
  d = params["params"]["MLP_0"]["Dense_0"]
  return d["kernel"], d["bias"]


def actor_after_first_layer(actor: Actor, params, pre: jax.Array, low, high) -> jax.Array:
  """`actor.apply(params, x, low, high)` from the first layer's pre-activation pre = x @ kernel +
  bias (`actor_first_layer`) instead of x: the same function, the later layers the same ops. A
  caller whose inputs are sums of broadcast parts can so build `pre` from the parts' products."""
  p = params["params"]["MLP_0"]
  x, n = nn.relu(pre), len(actor.hidden)
  for i in range(1, n):
    x = nn.relu(nn.Dense(actor.hidden[i]).apply({"params": p[f"Dense_{i}"]}, x))
  return _to_box(nn.Dense(actor.action_size).apply({"params": p[f"Dense_{n}"]}, x), low, high)


class TwinCritic(nn.Module):
  """Q1(s, a), Q2(s, a): two independent MLPs on [s, a]. With `bound` = H the outputs are
  -H sigmoid(f + offset), i.e. in [-H, 0] (HAC's bounded critic); with `q_init` the offset
  makes a critic whose MLP outputs f = 0 read q_init (HAC's optimistic initialisation near 0),
  without it the offset is 0 (Q = -H / 2 at f = 0). The two MLPs are modules "q1" and "q2"."""

  hidden: Sequence[int] = (300, 300)
  bound: float | None = None
  q_init: float | None = None

  @nn.compact
  def __call__(self, obs, action):
    x = jnp.concatenate([obs, action], axis=-1)
    q1 = MLP(self.hidden, 1, name="q1")(x)[..., 0]
    q2 = MLP(self.hidden, 1, name="q2")(x)[..., 0]
    return _bounded(q1, self.bound, self.q_init), _bounded(q2, self.bound, self.q_init)


def bounded_offset(bound: float, q_init: float | None) -> float:
  """The logit offset o with -bound sigmoid(o) = q_init (0 without q_init): HAC's reference
  critic starts near q_init = -0.067 instead of at -bound / 2."""
  if q_init is None:
    return 0.0
  if not -bound < q_init < 0:
    raise ValueError(f"q_init={q_init!r}: must lie strictly inside the critic's range "
                     f"(-{bound}, 0)")
  return -math.log(bound / -q_init - 1.0)


def _bounded(q, bound, q_init=None):
  """-bound sigmoid(q + offset) (HAC's critic range [-bound, 0], `bounded_offset`); q itself
  when bound is None."""
  return q if bound is None else -bound * nn.sigmoid(q + bounded_offset(bound, q_init))


def twin_q1(critic: TwinCritic, params, obs, action):
  """Q1 alone (the actor's objective)."""
  x = jnp.concatenate([obs, action], axis=-1)
  q = MLP(critic.hidden, 1).apply({"params": params["params"]["q1"]}, x)[..., 0]
  return _bounded(q, critic.bound, critic.q_init)




def target_policy_action(mean_action: jax.Array, key: jax.Array, noise_std, noise_clip,
                         low: jax.Array, high: jax.Array) -> jax.Array:
  """Target policy smoothing: a' = clip(pi'(s') + clip(eps, -c, c), low, high), eps ~ N(0, sigma^2).

  Noise in the action's own (absolute) units, as docs/tasks.md §2 gives it: sigma 0.2, c 0.5.
  """
  eps = jnp.clip(noise_std * jax.random.normal(key, mean_action.shape), -noise_clip, noise_clip)
  return jnp.clip(mean_action + eps, low, high)


def td_target(reward: jax.Array, discount: jax.Array, next_q1: jax.Array, next_q2: jax.Array,
              gamma) -> jax.Array:
  """Clipped double-Q target: y = r + gamma * d * min(Q1'(s', a'), Q2'(s', a')).

  `discount` is 0 at terminal states and 1 otherwise (a time limit is not terminal).
  """
  return reward + gamma * discount * jnp.minimum(next_q1, next_q2)


def critic_loss(q1: jax.Array, q2: jax.Array, target: jax.Array, kind: str = "mse") -> jax.Array:
  """Twin-critic TD loss: mean over the batch of l(Q1 - y) + l(Q2 - y), y held fixed.

  l is 1/2 x^2 ("mse") or the Huber loss with delta 1 ("huber", HIRO's choice).
  """
  y = jax.lax.stop_gradient(target)
  if kind == "mse":
    f = lambda d: 0.5 * jnp.square(d)
  elif kind == "huber":
    f = lambda d: optax.huber_loss(d, delta=1.0)
  else:
    raise ValueError(f"critic_loss kind={kind!r}; allowed: 'mse', 'huber'")
  return jnp.mean(f(q1 - y) + f(q2 - y))


def actor_loss(q1_of_policy: jax.Array) -> jax.Array:
  """Deterministic policy gradient objective: -mean Q1(s, pi(s))."""
  return -jnp.mean(q1_of_policy)


def soft_update(target, online, tau):
  """Polyak averaging of target networks: theta' <- tau theta + (1 - tau) theta'."""
  return jax.tree.map(lambda t, o: (1.0 - tau) * t + tau * o, target, online)


def exploration_action(mean_action: jax.Array, key: jax.Array, noise_std, low, high) -> jax.Array:
  """Gaussian exploration in absolute units (reference: sigma 1.0), clipped to the action box."""
  return jnp.clip(mean_action + noise_std * jax.random.normal(key, mean_action.shape), low, high)
