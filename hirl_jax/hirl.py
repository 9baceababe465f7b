"""HiRL's additions to HIRO (docs/tasks.md §3) as pure functions, named by the paper's equation numbers.

A *student* high level (actor pi_s, critic Q_s) is created fresh at the start of every phase,
trained on relabeled high-level data with its own TD loss plus distillation from the current
high level (pi_h, Q_h), proposes subgoals during the phase (multi-policy interaction), and is
merged into the high level at the phase's end.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from hirl_jax import td3


def eq5_policy_distillation(pi_h: jax.Array, pi_s: jax.Array) -> jax.Array:
  """E[(pi_h(s) - pi_s(s))^2]: squared distance summed over goal dims, averaged over the batch.
  pi_h is the teacher and receives no gradient."""
  return jnp.mean(jnp.sum(jnp.square(jax.lax.stop_gradient(pi_h) - pi_s), axis=-1))


def eq6_student_actor_loss(q_s_of_pi_s: jax.Array, pi_h: jax.Array, pi_s: jax.Array,
                           alpha_pi) -> jax.Array:
  """Negated eq. 6: -(E[Q_s(s, pi_s(s))] - alpha_pi E[(pi_h(s) - pi_s(s))^2]), to minimise."""
  return td3.actor_loss(q_s_of_pi_s) + alpha_pi * eq5_policy_distillation(pi_h, pi_s)


def eq7_student_td_loss(q1: jax.Array, q2: jax.Array, target: jax.Array,
                        kind: str = "mse") -> jax.Array:
  """The student's twin TD loss against its own target networks' y (TD3's critic loss)."""
  return td3.critic_loss(q1, q2, target, kind)


def eq8_critic_distillation(qh1: jax.Array, qh2: jax.Array, qs1: jax.Array,
                            qs2: jax.Array) -> jax.Array:
  """E[(Q_h(s, a) - Q_s(s, a))^2], twin by twin; Q_h receives no gradient."""
  sg = jax.lax.stop_gradient
  return jnp.mean(jnp.square(sg(qh1) - qs1) + jnp.square(sg(qh2) - qs2))


def eq9_student_critic_loss(q1, q2, target, qh1, qh2, alpha_q, kind: str = "mse") -> jax.Array:
  """eq. 7 + alpha_Q eq. 8."""
  return eq7_student_td_loss(q1, q2, target, kind) + alpha_q * eq8_critic_distillation(
      qh1, qh2, q1, q2)


def eq10_11_merge(theta_h, theta_s, beta):
  """theta_h <- beta theta_s + (1 - beta) theta_h, leaf by leaf (actor: eq. 10, critic: eq. 11)."""
  return jax.tree.map(lambda h, s: beta * s + (1.0 - beta) * h, theta_h, theta_s)


def eq12_subgoal_source(key: jax.Array, n: int, p_threshold, student_exists) -> jax.Array:
  """True where the student proposes the subgoal: with probability 1 - p_threshold while a
  student exists (u >= p_threshold, u ~ U[0, 1)), never otherwise. -> (n,) bool."""
  return jnp.logical_and(student_exists, jax.random.uniform(key, (n,)) >= p_threshold)


def alpha_q_schedule(phase_progress, alpha_q_max) -> jax.Array:
  """alpha_Q rises linearly from 0 at a phase's start to alpha_q_max at its end."""
  return alpha_q_max * jnp.clip(phase_progress, 0.0, 1.0)


def beta_schedule(merge_progress, beta_start, beta_end) -> jax.Array:
  """beta falls linearly from beta_start at the first merge (progress 0) to beta_end at the last
  merge (progress 1); the trainer's merge_beta gives progress = (k - 1) / (merges - 1)."""
  return beta_start + (beta_end - beta_start) * jnp.clip(merge_progress, 0.0, 1.0)
