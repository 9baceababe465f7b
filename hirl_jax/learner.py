"""A TD3 learner as named state plus pure update steps, shared by every level of every algorithm.

`TD3Nets` holds what fixes shapes (networks, action box, loss kind): static. `TD3State` holds
params, targets and optimiser states: a pytree that vmaps over seeds. `TD3Hyper` holds the
numeric hyperparameters: pytree leaves, so a sweep can vmap over them too.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Sequence

import jax
import jax.numpy as jnp
import optax
from flax import struct

from hirl_jax import hiro, td3


@struct.dataclass
class TD3Hyper:
  """Numeric TD3 hyperparameters (docs/tasks.md §2 defaults). Leaves: vmappable."""

  actor_lr: float = 1e-4
  critic_lr: float = 1e-3
  gamma: float = 0.99
  tau: float = 0.005
  policy_noise: float = 0.2  # target smoothing sigma, absolute action units
  noise_clip: float = 0.5
  explore_noise: float = 1.0  # exploration sigma, absolute action units


@struct.dataclass
class TD3State:
  actor: Any
  critic: Any
  actor_target: Any
  critic_target: Any
  actor_opt: Any
  critic_opt: Any


@dataclasses.dataclass(frozen=True)
class TD3Nets:
  """Static part of a TD3 learner: network shapes, the action box and the critic loss."""

  obs_size: int
  action_size: int
  low: tuple[float, ...]
  high: tuple[float, ...]
  hidden: Sequence[int] = (300, 300)
  loss: str = "mse"
  q_bound: float | None = None  # critics in [-q_bound, 0] (HAC), TD targets clipped to it
  q_init: float | None = None  # a bounded critic's value at initialisation (td3.TwinCritic)
  use_targets: bool = True  # False: TD targets from the online networks (HAC)

  @property
  def actor(self) -> td3.Actor:
    return td3.Actor(self.action_size, tuple(self.hidden))

  @property
  def critic(self) -> td3.TwinCritic:
    return td3.TwinCritic(tuple(self.hidden), self.q_bound, self.q_init)

  @property
  def action_min(self) -> jax.Array:
    return jnp.asarray(self.low, jnp.float32)

  @property
  def action_max(self) -> jax.Array:
    return jnp.asarray(self.high, jnp.float32)

  def act(self, actor_params, obs: jax.Array) -> jax.Array:
    """The deterministic policy pi(obs), any leading batch shape."""
    return self.actor.apply(actor_params, obs, self.action_min, self.action_max)

  def act_split(self, actor_params) -> hiro.FirstLayerSplit:
    """pi(obs) as its first layer and the rest (`hiro.FirstLayerSplit`), for callers that
    build the first layer's pre-activation from parts (HIRO's correction)."""
    kernel, bias = td3.actor_first_layer(actor_params)
    rest = lambda pre: td3.actor_after_first_layer(self.actor, actor_params, pre, self.action_min, self.action_max)
    return hiro.FirstLayerSplit(kernel, bias, rest)

  def q(self, critic_params, obs, action):
    return self.critic.apply(critic_params, obs, action)

  def q1(self, critic_params, obs, action):
    """Q1 alone, without evaluating Q2."""
    return td3.twin_q1(self.critic, critic_params, obs, action)


def _adam(lr):
  return optax.inject_hyperparams(optax.adam)(learning_rate=lr)


def td3_init(nets: TD3Nets, key: jax.Array, hp: TD3Hyper) -> TD3State:
  """Fresh random networks (flax default init), targets equal to them, fresh Adam states."""
  k_a, k_c = jax.random.split(key)
  obs = jnp.zeros((1, nets.obs_size))
  act = jnp.zeros((1, nets.action_size))
  actor = nets.actor.init(k_a, obs, nets.action_min, nets.action_max)
  critic = nets.critic.init(k_c, obs, act)
  return TD3State(actor=actor, critic=critic, actor_target=actor, critic_target=critic,
                  actor_opt=_adam(hp.actor_lr).init(actor),
                  critic_opt=_adam(hp.critic_lr).init(critic))


@struct.dataclass
class Batch:
  """Transitions (s, a, r, s', discount) with a leading batch axis."""

  obs: jax.Array
  action: jax.Array
  reward: jax.Array
  next_obs: jax.Array
  discount: jax.Array


def td3_target(nets: TD3Nets, st: TD3State, batch: Batch, key: jax.Array,
               hp: TD3Hyper) -> jax.Array:
  """y = r + gamma d min_i Q'_i(s', clip(pi'(s') + clip(eps)))  (TD3's target, eq. 10 of
  Fujimoto et al.). A bounded critic's target is clipped to its range [-q_bound, 0], as HAC's
  reference does: a target the critic cannot reach would only drive its sigmoid into
  saturation."""
  actor, critic = ((st.actor_target, st.critic_target) if nets.use_targets
                   else (st.actor, st.critic))
  a_next = td3.target_policy_action(nets.act(actor, batch.next_obs), key,
                                    hp.policy_noise, hp.noise_clip, nets.action_min, nets.action_max)
  q1, q2 = nets.q(critic, batch.next_obs, a_next)
  y = td3.td_target(batch.reward, batch.discount, q1, q2, hp.gamma)
  return y if nets.q_bound is None else jnp.clip(y, -nets.q_bound, 0.0)


def critic_step(nets: TD3Nets, st: TD3State, batch: Batch, key: jax.Array, hp: TD3Hyper,
                loss_of_q=None) -> tuple[TD3State, jax.Array]:
  """One Adam step on the twin critics. The loss is `loss_of_q(q1, q2, y)`, by default TD3's
  twin TD loss (HiRL's student passes eq. 9). Returns (state, loss)."""
  y = td3_target(nets, st, batch, key, hp)
  if loss_of_q is None:
    loss_of_q = lambda q1, q2, y: td3.critic_loss(q1, q2, y, nets.loss)

  def loss_fn(p):
    q1, q2 = nets.q(p, batch.obs, batch.action)
    return loss_of_q(q1, q2, y)

  loss, grads = jax.value_and_grad(loss_fn)(st.critic)
  updates, opt = _adam(hp.critic_lr).update(grads, st.critic_opt, st.critic)
  return st.replace(critic=optax.apply_updates(st.critic, updates), critic_opt=opt), loss


def actor_step(nets: TD3Nets, st: TD3State, obs: jax.Array, hp: TD3Hyper,
               loss_of_action=None) -> tuple[TD3State, jax.Array]:
  """One Adam step on the actor, then the soft update of both targets, as TD3 does at each
  delayed policy step. The loss is `loss_of_action(a, q1)` with a = pi(s) and q1 = Q1(s, a),
  by default -mean Q1 (HiRL's student passes eq. 6). Returns (state, loss)."""
  if loss_of_action is None:
    loss_of_action = lambda a, q1: td3.actor_loss(q1)

  def loss_fn(p):
    a = nets.act(p, obs)
    return loss_of_action(a, nets.q1(st.critic, obs, a))

  loss, grads = jax.value_and_grad(loss_fn)(st.actor)
  updates, opt = _adam(hp.actor_lr).update(grads, st.actor_opt, st.actor)
  actor = optax.apply_updates(st.actor, updates)
  st = st.replace(actor=actor, actor_opt=opt,
                  actor_target=td3.soft_update(st.actor_target, actor, hp.tau),
                  critic_target=td3.soft_update(st.critic_target, st.critic, hp.tau))
  return st, loss
