"""Two-level HAC (Levy et al., 2019; docs/tasks.md §4) as pure functions on the trainer's buffers.

Subgoals are states to reach. The trainer expresses them relative to the state they were set
in and moves them with HIRO's goal transition, which keeps the absolute target fixed, so
"reached" means the remaining offset is within `threshold`. Rewards are HAC's sparse 0 / -1
with the reached transitions terminal, and critics are bounded to [-H, 0].

- hindsight action transitions: the high level's action becomes the offset actually achieved;
- hindsight goal transitions ("future" strategy): a transition's goal becomes a state achieved
  later in the same subgoal attempt (low level) or episode (high level);
- subgoal testing: a tested subgoal the noise-free low level misses gives penalty -H, terminal.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def reached(offset: jax.Array, threshold) -> jax.Array:
  """Whether a goal offset (target - achieved, on the goal dims) is within `threshold`."""
  return jnp.linalg.norm(offset, axis=-1) < threshold


def sparse_reward(offset: jax.Array, threshold) -> tuple[jax.Array, jax.Array]:
  """HAC's reward 0 on reaching (then terminal: discount 0), -1 otherwise (discount 1)."""
  hit = reached(offset, threshold)
  return jnp.where(hit, 0.0, -1.0), jnp.where(hit, 0.0, 1.0)


def future_index(key: jax.Array, row: jax.Array, left: jax.Array, stride: int,
                 capacity: int) -> jax.Array:
  """A uniformly drawn row among `row`, `row + stride`, ..., `row + left * stride` (mod the
  ring's capacity): the same environment, 0..left steps (or segments) later."""
  k = jax.random.randint(key, row.shape, 0, left + 1)
  return (row + k * stride) % capacity


def hindsight_low(s, s2, future_s2, dims, threshold):
  """A low-level transition relabeled with the goal "reach future_s2": relative goals before
  and after the step, and HAC's reward and discount for it."""
  g = future_s2[..., dims] - s[..., dims]
  g2 = future_s2[..., dims] - s2[..., dims]
  r, d = sparse_reward(g2, threshold)
  return g, g2, r, d


def high_transition(s_first, s_last, g, task_goal, limits, dims, task_dims, radius,
                    horizon, use_penalty):
  """One high-level transition for a stored subgoal attempt.

  Subgoal-testing penalty (where `use_penalty`, i.e. a tested subgoal was missed): the
  original subgoal, reward -horizon, terminal. Otherwise the hindsight action transition:
  the achieved offset (clipped to the goal limits) as the action, reward 0 and terminal if
  the task goal is reached within `radius`, else -1. Returns (action, reward, discount).
  """
  achieved = jnp.clip(s_last[..., dims] - s_first[..., dims], -limits, limits)
  r, d = sparse_reward(s_last[..., task_dims] - task_goal, radius)
  action = jnp.where(use_penalty[..., None], g, achieved)
  reward = jnp.where(use_penalty, -float(horizon), r)
  discount = jnp.where(use_penalty, 0.0, d)
  return action, reward, discount
