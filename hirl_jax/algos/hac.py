"""HAC (Levy et al., 2019; docs/tasks.md §4), two levels: subgoals are positions reached within a
threshold; hindsight action and goal transitions, subgoal testing with penalty -H, critics
bounded to [-H, 0] (H: the level's steps per episode) and no target networks. The transition
maths is hirl_jax/hac.py; here is how the trainer's segments become HAC's batches.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax
import jax.numpy as jnp

from hirl_jax import hac, hiro
from hirl_jax.learner import Batch
from hirl_jax.algos.two_level import TwoLevel


@dataclasses.dataclass(frozen=True)
class Hac(TwoLevel):
  name: str = "hac"
  # each bounded critic's value at initialisation, as HAC's reference sets it (its critic.py:
  # q_init = -0.067, an optimistic start near 0); None starts at -H / 2
  hac_q_init: float | None = -0.067

  # goals are positions; its reference's critic loss is the squared TD error (critic.py), which
  # a bounded critic needs: the Huber loss caps the gradient the sigmoid then shrinks
  # (docs/results/point/README.md)
  config_defaults: ClassVar[dict] = {"goal_space": "xy", "critic_loss": "mse"}

  def validate(self, env, cfg) -> None:
    super().validate(env, cfg)
    if self.hac_q_init is not None and not -cfg.c < self.hac_q_init < 0:
      raise ValueError(f"hac_q_init={self.hac_q_init!r}: must be null or inside the low level's "
                       f"critic range (-c, 0) = (-{cfg.c}, 0)")

  def net_options(self, tr, level):
    steps = tr.cfg.c if level == "lo" else tr.env.config.episode_length // tr.cfg.c
    return {"q_bound": float(steps), "q_init": self.hac_q_init, "use_targets": False}

  def subgoal_tests(self, tr, st, key, warm):
    """Each env's subgoal is tested (the low level acts noise-free) with probability
    hac_test_prob, never in the warm-up."""
    u = jax.random.uniform(key, (tr.cfg.num_envs,))
    return jnp.logical_and(jnp.logical_not(warm), u < st.hyper.hac_test_prob)

  def low_batch(self, tr, st, key):
    """Sparse rewards on the stored subgoal, a `her_ratio` share relabeled with a state reached
    later in the same subgoal attempt."""
    cfg, buf, hp = tr.cfg, st.lo_buf, st.hyper
    k_i, k_f, k_h = jax.random.split(key, 3)
    idx = jax.random.randint(k_i, (cfg.batch_size,), 0, jnp.maximum(buf.size, 1))
    rows = jax.tree.map(lambda d: d[idx], buf.data)
    fut = hac.future_index(k_f, idx, cfg.c - 1 - rows["step_in_segment"], cfg.num_envs, buf.capacity)
    g_h, g2_h, r_h, d_h = hac.hindsight_low(rows["obs"], rows["next_obs"],
                                            buf.data["next_obs"][fut], tr.dims, hp.hac_threshold)
    r_o, d_o = hac.sparse_reward(rows["next_subgoal"], hp.hac_threshold)
    her = jax.random.uniform(k_h, idx.shape) < hp.her_ratio
    pick = lambda a, b: jnp.where(her.reshape(her.shape + (1,) * (a.ndim - 1)), a, b)
    g, g2 = pick(g_h, rows["subgoal"]), pick(g2_h, rows["next_subgoal"])
    return Batch(obs=hiro.low_level_input(rows["obs"], g), action=rows["action"],
                 reward=pick(r_h, r_o), next_obs=hiro.low_level_input(rows["next_obs"], g2),
                 discount=pick(d_h, d_o))

  def high_sample(self, tr, st, key):
    """Hindsight action transitions, subgoal-testing penalties for tested subgoals the low level
    missed (half of those draws), and a `her_ratio` share with the task goal replaced by a
    position reached later in the same episode."""
    cfg, buf, hp, env = tr.cfg, st.hi_buf, st.hyper, tr.env
    k_i, k_f, k_h, k_p = jax.random.split(key, 4)
    idx = jax.random.randint(k_i, (cfg.batch_size,), 0, jnp.maximum(buf.size, 1))
    rows = jax.tree.map(lambda d: d[idx], buf.data)
    s0, s1 = rows["states"][:, 0], rows["states"][:, -1]
    n = cfg.num_envs
    age = (buf.ptr - 1 - idx) % buf.capacity  # rows written after this one
    left = jnp.minimum(env.config.episode_length // cfg.c - 1 - rows["segment"], age // n)
    fut = hac.future_index(k_f, idx, left, n, buf.capacity)
    task_dims = jnp.arange(env.goal_size)
    achieved = buf.data["states"][fut, -1][:, task_dims]
    her = jax.random.uniform(k_h, idx.shape) < hp.her_ratio
    tg = jnp.where(her[:, None], achieved, rows["task_goal"])
    missed = jnp.logical_not(hac.reached(hiro.goal_transition(s0, rows["subgoal"], s1, tr.dims),
                                         hp.hac_threshold))
    penalty = rows["tested"] & missed & (jax.random.uniform(k_p, idx.shape) < 0.5)
    action, reward, discount = hac.high_transition(
        s0, s1, rows["subgoal"], tg, tr.limits, tr.dims, task_dims, env.config.success_radius,
        cfg.c, penalty)
    return Batch(obs=jnp.concatenate([s0, tg], -1), action=action, reward=reward,
                 next_obs=jnp.concatenate([s1, tg], -1), discount=discount)
