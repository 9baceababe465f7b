"""The two-level hierarchy HIRO, HAC and HiRL share (docs/tasks.md §2): every c env steps the high level
proposes a relative subgoal on the goal space; in between the subgoal moves by the goal
transition; the low level acts on its state (own x, y zeroed) and the subgoal and is rewarded
-||s + g - s'||. The high level's transition is the segment: (s_t, g_t, 0.1 x the summed task
reward, s_{t+c}), stored with the segment's states and actions for relabeling.

`TwoLevel` stores the stored subgoal as the high level's action (no relabeling); HIRO
(algos/hiro.py) relabels it, HAC (algos/hac.py) replaces the transitions by its hindsight ones.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from hirl_jax import hiro
from hirl_jax.learner import Batch, TD3Nets, td3_init
from hirl_jax.algos.base import Algorithm, check_update_count
from hirl_jax.buffer import buffer_add, buffer_sample


def goal_dims_and_limits(env, kind: str) -> tuple[np.ndarray, np.ndarray]:
  """The goal space on `env`'s state. A point robot has only x, y: both kinds are x, y ±10."""
  if kind not in ("full", "xy"):
    raise ValueError(f"goal_space={kind!r}; allowed: 'full', 'xy'")
  if getattr(env.task, "robot", None) == "point":
    return np.arange(2), np.array([10.0, 10.0], np.float32)
  return hiro.goal_space(kind, env.goal_size)


def _uniform(key, shape, low, high):
  return jax.random.uniform(key, shape, minval=low, maxval=high)


@dataclasses.dataclass(frozen=True)
class TwoLevel(Algorithm):
  name: str = "two_level"

  hierarchical: ClassVar[bool] = True
  loss_names: ClassVar[tuple[str, ...]] = ("lo_critic", "lo_actor", "hi_critic", "hi_actor")

  # Setup ------------------------------------------------------------------------------------
  def validate(self, env, cfg) -> None:
    check_update_count(cfg, "high", cfg.update_ratio * cfg.segments_per_iter * cfg.num_envs)
    goal_dims_and_limits(env, cfg.goal_space)
    if not hasattr(env, "task"):
      raise ValueError(f"algo={self.name!r}: hierarchical algorithms need a maze env (envs.make)")

  def goal_space(self, env, cfg):
    return goal_dims_and_limits(env, cfg.goal_space)

  def net_options(self, tr, level: str) -> dict:
    """Extra TD3Nets arguments for level "lo" or "hi" (HAC bounds its critics)."""
    return {}

  def networks(self, tr):
    env, cfg, g = tr.env, tr.cfg, len(tr.dims)
    lim = np.asarray(tr.limits)
    lo = TD3Nets(env.observation_size + g, env.action_size, tr.action_low, tr.action_high,
                 cfg.hidden_lo, cfg.critic_loss, **self.net_options(tr, "lo"))
    hi = TD3Nets(env.observation_size + env.goal_size, g, tuple(-lim), tuple(lim), cfg.hidden_hi,
                 cfg.critic_loss, **self.net_options(tr, "hi"))
    return lo, hi

  def init_high(self, tr, key, hyper):
    k_hi, _ = jax.random.split(key)  # the second key is a student's (algos/hirl.py)
    return td3_init(tr.hi_nets, k_hi, hyper.hi), None

  def buffer_rows(self, tr):
    f32, env, c = jnp.float32, tr.env, tr.cfg.c
    n_obs, n_act, g = env.observation_size, env.action_size, len(tr.dims)
    lo = {"obs": jnp.zeros(n_obs, f32), "subgoal": jnp.zeros(g, f32),
          "action": jnp.zeros(n_act, f32), "reward": jnp.zeros((), f32),
          "next_obs": jnp.zeros(n_obs, f32), "next_subgoal": jnp.zeros(g, f32),
          "discount": jnp.zeros((), f32), "step_in_segment": jnp.zeros((), jnp.int32)}
    hi = {"states": jnp.zeros((c + 1, n_obs), f32), "actions": jnp.zeros((c, n_act), f32),
          "subgoal": jnp.zeros(g, f32), "reward": jnp.zeros((), f32),
          "task_goal": jnp.zeros(env.goal_size, f32), "discount": jnp.zeros((), f32),
          "tested": jnp.zeros((), bool), "segment": jnp.zeros((), jnp.int32)}
    return lo, hi

  # Acting -----------------------------------------------------------------------------------
  def acting_obs(self, tr, env_state):
    return env_state.obs

  def low_input(self, obs, subgoal):
    return hiro.low_level_input(obs, subgoal)

  def proposed_subgoal(self, tr, st, obs, key, student_on):
    """The mean subgoal (N, G) before exploration noise, and where a student proposed it."""
    return tr.hi_nets.act(st.hi.actor, obs), jnp.zeros(obs.shape[0], bool)

  def subgoal(self, tr, st, env_state, key, warm, noise, student_on=False):
    """With noise: Gaussian exploration clipped to the limits, uniform in the warm-up.
    Without (the evaluation): the high level alone."""
    nets, obs = tr.hi_nets, tr.flat_obs(env_state)
    if not noise:
      return nets.act(st.hi.actor, obs), jnp.zeros(obs.shape[0], bool)
    k_n, k_u, k_src = jax.random.split(key, 3)
    mean, from_student = self.proposed_subgoal(tr, st, obs, k_src, student_on)
    g = jnp.clip(mean + st.hyper.hi.explore_noise * jax.random.normal(k_n, mean.shape),
                 nets.action_min, nets.action_max)
    return jnp.where(warm, _uniform(k_u, mean.shape, nets.action_min, nets.action_max), g), from_student

  def next_subgoal(self, tr, s, g, s_next):
    return hiro.goal_transition(s, g, s_next, tr.dims)

  def store(self, tr, st, tr_steps, subgoal, env_start, tested):
    cfg, dims = tr.cfg, tr.dims
    n = cfg.num_envs
    flat = lambda x: x.reshape((-1,) + x.shape[2:])
    s, g, s2 = tr_steps["s"], tr_steps["g"], tr_steps["s2"]
    lo = {"obs": flat(s), "subgoal": flat(g), "action": flat(tr_steps["a"]),
          "reward": flat(hiro.intrinsic_reward(s, g, s2, dims)), "next_obs": flat(s2),
          "next_subgoal": flat(tr_steps["g2"]),
          "discount": jnp.ones(cfg.c * n),  # the time limit is not terminal
          "step_in_segment": jnp.repeat(jnp.arange(cfg.c, dtype=jnp.int32), n)}
    states = jnp.concatenate([s, s2[-1:]], axis=0)  # (c + 1, N, obs)
    hi = {"states": jnp.swapaxes(states, 0, 1), "actions": jnp.swapaxes(tr_steps["a"], 0, 1),
          "subgoal": subgoal, "reward": st.hyper.high_reward_scale * tr_steps["task_r"].sum(0),
          "task_goal": env_start.info["goal"], "discount": jnp.ones(n),
          "tested": tested if tested is not None else jnp.zeros(n, bool),
          "segment": (env_start.info["step"] // cfg.c).astype(jnp.int32)}
    with jax.named_scope("store"):
      st = st.replace(hi_buf=buffer_add(st.hi_buf, hi))
    return st.replace(lo_buf=buffer_add(st.lo_buf, lo))

  # Learning ---------------------------------------------------------------------------------
  def low_batch(self, tr, st, key):
    rows = buffer_sample(st.lo_buf, key, tr.cfg.batch_size)
    return Batch(obs=hiro.low_level_input(rows["obs"], rows["subgoal"]), action=rows["action"],
                 reward=rows["reward"],
                 next_obs=hiro.low_level_input(rows["next_obs"], rows["next_subgoal"]),
                 discount=rows["discount"])

  def high_batch(self, tr, st, rows, key) -> Batch:
    """The high level's batch from sampled rows: the stored subgoal as the action."""
    tg = rows["task_goal"]
    return Batch(obs=jnp.concatenate([rows["states"][:, 0], tg], -1), action=rows["subgoal"],
                 reward=rows["reward"],
                 next_obs=jnp.concatenate([rows["states"][:, -1], tg], -1),
                 discount=rows["discount"])

  def high_sample(self, tr, st, key) -> Batch:
    k_s, k_r = jax.random.split(key)
    return self.high_batch(tr, st, buffer_sample(st.hi_buf, k_s, tr.cfg.batch_size), k_r)

  def update_high(self, tr, st, key, t):
    hi, cl, al = tr.td3_updates(tr.hi_nets, st.hi, st.hyper.hi, key, tr.n_hi_updates,
                                lambda k: self.high_sample(tr, st, k))
    return st.replace(hi=hi), {"hi_critic": cl, "hi_actor": al}

  def params(self, st):
    return [st.lo.actor, st.lo.critic, st.hi.actor, st.hi.critic]

  # The noise-free policy, one env at a time -------------------------------------------------
  def policy_step(self, tr, st, carry, obs, goal):
    """A subgoal from the high level every c steps, moved by the goal transition in between;
    the low level acts on it."""
    new = tr.hi_nets.act(st.hi.actor, jnp.concatenate([obs, goal], axis=-1))
    kept = hiro.goal_transition(carry.prev_obs, carry.subgoal, obs, tr.dims)
    g = jnp.where(carry.t % tr.cfg.c == 0, new, kept)
    action = tr.lo_nets.act(st.lo.actor, hiro.low_level_input(obs, g))
    return action, carry.replace(t=carry.t + 1, subgoal=g, prev_obs=obs)
