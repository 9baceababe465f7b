"""Gym's Pendulum-v1 in pure JAX, with the maze envs' interface: a standard small control task
to check flat TD3 against its known level (about -150 to -200 return per 200-step episode).

Dynamics, reward and start distribution are Pendulum-v1's; it has no goal (goal_size 0).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from envs.env import State


@dataclasses.dataclass(frozen=True)
class PendulumConfig:
  episode_length: int = 200
  max_speed: float = 8.0
  max_torque: float = 2.0
  dt: float = 0.05
  g: float = 10.0
  success_angle: float = 0.5  # "success": |angle| below this at the final step (radians)


def _angle(th):
  return ((th + jnp.pi) % (2 * jnp.pi)) - jnp.pi


class Pendulum:
  observation_size = 3  # cos, sin, angular velocity
  action_size = 1
  goal_size = 0
  eval_goal_names = ("swingup",)

  def __init__(self, config: PendulumConfig = PendulumConfig()):
    self.config = config
    self.dt = config.dt
    self.action_low = jnp.array([-config.max_torque])
    self.action_high = jnp.array([config.max_torque])
    self.eval_goals = jnp.zeros((1, 0))

  def _state(self, th, thdot, reward, step):
    goal = jnp.zeros((0,))
    dist = jnp.abs(_angle(th))
    info = {"goal": goal, "distance": dist, "success": dist < self.config.success_angle,
            "step": step}
    obs = jnp.stack([jnp.cos(th), jnp.sin(th), thdot])
    return State(data=jnp.stack([th, thdot]), obs=obs, reward=reward,
                 done=step >= self.config.episode_length, metrics={}, info=info)

  def reset(self, key: jax.Array, goal=None) -> State:
    k_th, k_v = jax.random.split(key)
    th = jax.random.uniform(k_th, (), minval=-jnp.pi, maxval=jnp.pi)
    thdot = jax.random.uniform(k_v, (), minval=-1.0, maxval=1.0)
    return self._state(th, thdot, jnp.zeros(()), jnp.zeros((), jnp.int32))

  def step(self, state: State, action: jax.Array) -> State:
    c = self.config
    th, thdot = state.data[0], state.data[1]
    u = jnp.clip(action[0], -c.max_torque, c.max_torque)
    cost = _angle(th) ** 2 + 0.1 * thdot ** 2 + 0.001 * u ** 2
    thdot = jnp.clip(thdot + (3 * c.g / 2 * jnp.sin(th) + 3.0 * u) * c.dt, -c.max_speed,
                     c.max_speed)
    th = th + thdot * c.dt
    return self._state(th, thdot, -cost, state.info["step"] + 1)
