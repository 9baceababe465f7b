"""Flat TD3 on the task's observation and goal: the paper's flat baseline (Fujimoto et al., 2018,
with the trainer's schedule of one critic step per env step and an actor step every 2)."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from hirl_jax.learner import Batch, TD3Nets
from hirl_jax.algos.base import Algorithm
from hirl_jax.buffer import buffer_add, buffer_sample


@dataclasses.dataclass(frozen=True)
class TD3(Algorithm):
  name: str = "td3"

  def networks(self, tr):
    env, cfg = tr.env, tr.cfg
    nets = TD3Nets(env.observation_size + env.goal_size, env.action_size, tr.action_low,
                   tr.action_high, cfg.hidden_lo, cfg.critic_loss)
    return nets, None

  def buffer_rows(self, tr):
    f32, env = jnp.float32, tr.env
    o = env.observation_size + env.goal_size
    row = {"obs_goal": jnp.zeros(o, f32), "action": jnp.zeros(env.action_size, f32),
           "reward": jnp.zeros((), f32), "next_obs_goal": jnp.zeros(o, f32),
           "discount": jnp.zeros((), f32)}
    return row, None

  def store(self, tr, st, tr_steps, subgoal, env_start, tested):
    flat = lambda x: x.reshape((-1,) + x.shape[2:])
    one = jnp.ones(tr.cfg.c * tr.cfg.num_envs)  # the time limit is not terminal (docs/tasks.md §1.4)
    rows = {"obs_goal": flat(tr_steps["o"]), "action": flat(tr_steps["a"]),
            "reward": flat(tr_steps["task_r"]), "next_obs_goal": flat(tr_steps["o2"]),
            "discount": one}
    return st.replace(lo_buf=buffer_add(st.lo_buf, rows))

  def low_batch(self, tr, st, key):
    rows = buffer_sample(st.lo_buf, key, tr.cfg.batch_size)
    return Batch(obs=rows["obs_goal"], action=rows["action"], reward=rows["reward"],
                 next_obs=rows["next_obs_goal"], discount=rows["discount"])
