"""MJX maze tasks of HIRO (Ant Maze, Ant Push, Ant Fall) and a cheap point-mass maze.

`envs.make(name, **overrides)` builds one; `envs.TASKS` lists the tasks as data.
"""

import os

# Rendering on a machine without a display: CPU OpenGL (osmesa) unless the user chose a backend.
# MuJoCo reads this when it is first imported, so it is set before anything imports mujoco.
os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

from envs.env import (MJX_ANT_PHYSICS, MJX_BLOCK_PHYSICS, MJX_PHYSICS, REFERENCE_PHYSICS,  # noqa: E402
                      EnvConfig, MazeEnv, State, default_physics, make_config)
from envs.maze import Physics, build_xml  # noqa: E402
from envs.tasks import TASKS, Task  # noqa: E402


def to_brax(env: MazeEnv):
  """`env` as a `brax.envs.Env` (envs/brax_bridge.py); imports brax on first use."""
  from envs import brax_bridge
  return brax_bridge.to_brax(env)


def brax_wrap(env, episode_length: int = 1000, action_repeat: int = 1, randomization_fn=None):
  """The `wrap_env_fn` for brax's trainers on these tasks (envs/brax_bridge.py)."""
  from envs import brax_bridge
  return brax_bridge.brax_wrap(env, episode_length, action_repeat, randomization_fn)


def make(name: str, **overrides) -> MazeEnv:
  """The task `name` ("antmaze", "antpush", "antfall", "pointmaze", "pointswitchback",
  "pointhairpin", "pointzigzag") with config overrides."""
  if name not in TASKS:
    raise ValueError(f"unknown env {name!r}; allowed: {sorted(TASKS)}")
  return MazeEnv(TASKS[name], make_config(TASKS[name], **overrides))


__all__ = ["make", "MazeEnv", "State", "EnvConfig", "Physics", "Task", "TASKS", "build_xml",
           "make_config", "to_brax", "brax_wrap", "MJX_PHYSICS", "MJX_ANT_PHYSICS",
           "MJX_BLOCK_PHYSICS", "REFERENCE_PHYSICS", "default_physics"]
