"""HIRO's hierarchy as pure functions (docs/tasks.md §2): relative subgoals, the goal transition, the
intrinsic reward, the low level's input and the off-policy goal correction.

A goal lives on `dims` of the low-level state: qpos[0:15] by default, or x, y (x, y, z on Fall).
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

# docs/tasks.md §2: limits of the 15-D goal space (position, orientation, joint angles).
GOAL_LIMITS_15D = np.array([10, 10, 0.5, 1, 1, 1, 1, 0.5, 0.3, 0.5, 0.3, 0.5, 0.3, 0.5, 0.3],
                           np.float32)


def goal_space(kind: str, task_goal_dims: int) -> tuple[np.ndarray, np.ndarray]:
  """(state dims, limits) of a goal space: "full" (15-D) or "xy" (2-D; 3-D with z on Fall)."""
  if kind == "full":
    return np.arange(15), GOAL_LIMITS_15D
  if kind == "xy":
    lim = np.array([10.0, 10.0, 0.5][:task_goal_dims], np.float32)
    return np.arange(task_goal_dims), lim
  raise ValueError(f"goal_space={kind!r}; allowed: 'full', 'xy'")


def goal_transition(s: jax.Array, g: jax.Array, s_next: jax.Array, dims) -> jax.Array:
  """g' = s + g - s' on the goal dims (not clipped): the same absolute target, re-expressed."""
  return s[..., dims] + g - s_next[..., dims]


def intrinsic_reward(s: jax.Array, g: jax.Array, s_next: jax.Array, dims) -> jax.Array:
  """r_lo = -||s + g - s'|| on the goal dims."""
  return -jnp.linalg.norm(goal_transition(s, g, s_next, dims), axis=-1)


def low_level_state(s: jax.Array) -> jax.Array:
  """The state part of the low level's input: the state with its own x, y zeroed."""
  return s.at[..., :2].set(0.0)


def low_level_input(s: jax.Array, g: jax.Array) -> jax.Array:
  """The low level sees its state with its own x, y zeroed, and the subgoal."""
  return jnp.concatenate([low_level_state(s), g], axis=-1)


class FirstLayerSplit(NamedTuple):
  """A low-level policy given as its first layer and the rest: pi(x) = rest(x @ kernel + bias)
  (`TD3Nets.act_split`). kernel: (obs + G, H); bias: (H,); rest: (..., H) -> (..., A)."""

  kernel: jax.Array
  bias: jax.Array
  rest: Callable[[jax.Array], jax.Array]


def goal_sequence(g0: jax.Array, states: jax.Array, dims) -> jax.Array:
  """Goals g_0..g_{c-1} that g0 becomes under the goal transition along states s_0..s_{c-1}.

  Closed form of iterating g_{i+1} = s_i + g_i - s_{i+1}: g_i = g_0 + s_0 - s_i.
  g0: (..., G); states: (..., c, obs) -> (..., c, G).
  """
  s = states[..., dims]
  return g0[..., None, :] + s[..., :1, :] - s


def correction_candidates(key: jax.Array, g_orig: jax.Array, s_first: jax.Array,
                          s_last: jax.Array, dims, limits, n_random: int = 8) -> jax.Array:
  """HIRO's 10 candidates (n_random = 8): the original goal, s_{t+c} - s_t, and n_random draws from
  N(s_{t+c} - s_t, (0.5 limits)^2); all clipped to the goal limits. -> (B, 2 + n_random, G)."""
  lim = jnp.asarray(limits)
  diff = s_last[..., dims] - s_first[..., dims]
  noise = 0.5 * lim * jax.random.normal(key, diff.shape[:-1] + (n_random,) + diff.shape[-1:])
  cands = jnp.concatenate([g_orig[..., None, :], diff[..., None, :], diff[..., None, :] + noise],
                          axis=-2)
  return jnp.clip(cands, -lim, lim)


def correction_inputs(candidates: jax.Array, states: jax.Array, dims) -> jax.Array:
  """The low-level inputs under every candidate: candidates (B, K, G), states (B, c, obs) =
  s_t..s_{t+c-1} -> (B, K, c, obs + G), each candidate carried along by the goal transition."""
  goals = goal_sequence(candidates, states[:, None], dims)  # (B, K, c, G)
  s = jnp.broadcast_to(states[:, None], goals.shape[:-1] + states.shape[-1:])
  return low_level_input(s, goals)


def correction_first_layer(candidates: jax.Array, states: jax.Array, split: FirstLayerSplit,
                           dims) -> jax.Array:
  """The low-level policy's first-layer pre-activation on `correction_inputs(candidates,
  states, dims)`, without building those inputs. The input under candidate g~ at step i is
  [s_i', g~ + s_t - s_i] (s' with x, y zeroed; goal dims), so with kernel = [W_s; W_g]:
      pre = (s_i' W_s + (s_t - s_i) W_g + bias)  +  g~ W_g
  a (B, c, H) part per step plus a (B, K, H) part per candidate: the first layer's matmuls shrink
  from B K c rows to B c + B K. The same function up to float rounding. -> (B, K, c, H)."""
  n_obs = states.shape[-1]
  w_s, w_g = split.kernel[:n_obs], split.kernel[n_obs:]
  s = states[..., dims]
  per_step = low_level_state(states) @ w_s + (s[:, :1] - s) @ w_g + split.bias  # (B, c, H)
  per_cand = candidates @ w_g  # (B, K, H)
  return per_step[:, None] + per_cand[:, :, None]


def correction_scores(candidates: jax.Array, states: jax.Array, actions: jax.Array,
                      low_policy: Callable[[jax.Array], jax.Array] | FirstLayerSplit,
                      dims) -> jax.Array:
  """log-likelihood proxy -1/2 sum_i ||a_i - pi_lo(s_i, g~_i)||^2 for every candidate.

  candidates (B, K, G); states (B, c, obs) = s_t..s_{t+c-1}; actions (B, c, A). All
  B x K x c low-level actions come from ONE batched call of `low_policy` on (B, K, c, obs + G);
  a `FirstLayerSplit` policy gets its first layer from `correction_first_layer` instead.
  """
  if isinstance(low_policy, FirstLayerSplit):
    pred = low_policy.rest(correction_first_layer(candidates, states, low_policy, dims))
  else:
    pred = low_policy(correction_inputs(candidates, states, dims))  # (B, K, c, A)
  return -0.5 * jnp.sum(jnp.square(actions[:, None] - pred), axis=(-1, -2))


def off_policy_correction(key: jax.Array, g_orig: jax.Array, states: jax.Array,
                          actions: jax.Array, low_policy, dims, limits,
                          n_random: int = 8) -> jax.Array:
  """Relabels a batch of high-level actions (docs/tasks.md §2): the candidate goal that best explains the
  stored low-level actions under the current low-level policy (a callable on low-level inputs,
  or a `FirstLayerSplit`: see `correction_scores`).

  states: (B, c + 1, obs) = s_t..s_{t+c}; actions: (B, c, A); g_orig: (B, G) -> (B, G).
  n_random: the random candidates besides g_orig and s_{t+c} - s_t (reference: 8).
  """
  cands = correction_candidates(key, g_orig, states[:, 0], states[:, -1], dims, limits, n_random)
  scores = correction_scores(cands, states[:, :-1], actions, low_policy, dims)
  best = jnp.argmax(scores, axis=-1)
  return jnp.take_along_axis(cands, best[:, None, None], axis=1)[:, 0]
