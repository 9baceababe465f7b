"""What an algorithm is to the trainer: a frozen dataclass of its own static fields plus the hooks
`hirl_jax.train.Trainer` calls. The trainer owns the loop (segments, updates, blocks, the
evaluation); an algorithm says what its networks are, how it picks subgoals, what it stores,
how it updates and what happens at phase boundaries.

Every hook takes the trainer `tr` first, for what the loop shares: `tr.env`, `tr.cfg` (the
TrainConfig), `tr.lo_nets` / `tr.hi_nets`, `tr.dims` / `tr.limits` (the goal space),
`tr.td3_updates` and `tr.low_action`. The defaults here are those of an algorithm without a
high level (flat TD3) and without phases.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from hirl_jax.learner import TD3Nets, TD3State


def check_update_count(cfg, level: str, n: float) -> None:
  """`n` critic updates per iteration must be a positive multiple of policy_delay."""
  n_int = int(round(n))
  if n_int < cfg.policy_delay or n_int % cfg.policy_delay:
    raise ValueError(
        f"update_ratio={cfg.update_ratio!r}: gives {n} {level}-level critic updates per "
        f"iteration; it must be a positive multiple of policy_delay={cfg.policy_delay} (change "
        f"update_ratio, num_envs or segments_per_iter)")


@dataclasses.dataclass(frozen=True)
class Algorithm:
  """Base class: subclasses are frozen dataclasses whose fields are their static config."""

  name: str = "algorithm"  # the registry's name for this configuration (hirl_jax.algos)

  hierarchical: ClassVar[bool] = False  # whether it picks subgoals (a high level acts)
  # TrainConfig values it asks for unless the user sets them (hirl_jax.algos.train_config)
  config_defaults: ClassVar[dict] = {}
  # fields that tell its registered variants apart (Hiro's relabel): set by the name only
  variant_fields: ClassVar[tuple[str, ...]] = ()

  # Setup ------------------------------------------------------------------------------------
  def validate(self, env, cfg) -> None:
    """Raise ValueError (naming the key, the value and what is allowed) on a bad setting."""

  def goal_space(self, env, cfg) -> tuple[np.ndarray, np.ndarray]:
    """The subgoal's state dimensions and their limits (none without a high level)."""
    return np.zeros(0, np.int32), np.zeros(0, np.float32)

  def networks(self, tr) -> tuple[TD3Nets, TD3Nets | None]:
    """(low level's or flat agent's networks, high level's networks or None)."""
    raise NotImplementedError

  def init_high(self, tr, key: jax.Array, hyper) -> tuple[TD3State | None, TD3State | None]:
    """(high level, student high level): fresh learners, or None where there is none."""
    return None, None

  def buffer_rows(self, tr) -> tuple[dict, dict | None]:
    """An example row of the low level's replay buffer and of the high level's (or None)."""
    raise NotImplementedError

  # Acting -----------------------------------------------------------------------------------
  def acting_obs(self, tr, env_state) -> jax.Array:
    """What the low level (or flat agent) observes besides its subgoal: (N, obs)."""
    return tr.flat_obs(env_state)

  def low_input(self, obs: jax.Array, subgoal: jax.Array) -> jax.Array:
    """The low level's network input from `acting_obs` and the subgoal."""
    return obs

  def subgoal_tests(self, tr, st, key: jax.Array, warm) -> jax.Array | None:
    """(N,) bool: where this segment's low level acts noise-free (HAC's subgoal tests)."""
    return None

  def subgoal(self, tr, st, env_state, key, warm, noise: bool, student_on=False):
    """New subgoals (N, G) and (N,) bool where a student proposed them."""
    n = env_state.obs.shape[0]
    return jnp.zeros((n, 0)), jnp.zeros(n, bool)

  def next_subgoal(self, tr, s: jax.Array, g: jax.Array, s_next: jax.Array) -> jax.Array:
    """The subgoal after one env step from s to s_next, inside a segment."""
    return g

  def store(self, tr, st, tr_steps: dict, subgoal, env_start, tested):
    """The state with a segment's transitions added to the buffers. `tr_steps` holds the
    segment's per-step arrays (c, N, ...): s, o, o2, g, a, s2, g2, task_r, done; `env_start` is
    the env state the segment started from."""
    raise NotImplementedError

  # Learning ---------------------------------------------------------------------------------
  loss_names: ClassVar[tuple[str, ...]] = ("lo_critic", "lo_actor")

  def low_batch(self, tr, st, key):
    """A batch for the low level's (or flat agent's) TD3 step."""
    raise NotImplementedError

  def update_high(self, tr, st, key, t):
    """The high level's updates one iteration owes: (state, losses). `t`: env steps so far."""
    return st, {}

  # Phases -----------------------------------------------------------------------------------
  def iteration_start(self, tr, st, t):
    """Before an iteration's segments, at env step t: (state, whether a student acts)."""
    return st, jnp.asarray(False)

  def iteration_end(self, tr, st, t):
    """After an iteration's updates (the iteration started at env step t)."""
    return st

  def iteration_logs(self, tr, counts: dict) -> dict:
    """Per-iteration values the block averages (counts: the iteration's segment counts)."""
    return {}

  def n_phases(self, total_steps: int) -> int:
    return 0

  def merge_steps(self, total_steps: int) -> tuple[int, ...]:
    return ()

  def params(self, st) -> list:
    """Every network's parameters in the state (checked for non-finite values each block)."""
    return [st.lo.actor, st.lo.critic]

  # The noise-free policy, one env at a time -------------------------------------------------
  def policy_step(self, tr, st, carry, obs, goal):
    """(action, next carry) for one env: see Trainer.policy_step."""
    flat = jnp.concatenate([obs, goal], axis=-1)
    return tr.lo_nets.act(st.lo.actor, flat), carry.replace(t=carry.t + 1)
