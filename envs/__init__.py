"""MJX maze tasks of HIRO (Ant Maze, Ant Push, Ant Fall) and a cheap point-mass maze.

`envs.make(name, **overrides)` builds one; `envs.TASKS` lists the tasks as data.
"""

from envs.env import (MJX_BLOCK_PHYSICS, MJX_PHYSICS, REFERENCE_PHYSICS, EnvConfig, MazeEnv,
                      State, default_physics, make_config)
from envs.maze import Physics, build_xml
from envs.tasks import TASKS, Task


def make(name: str, **overrides) -> MazeEnv:
  """The task `name` ("antmaze", "antpush", "antfall", "pointmaze") with config overrides."""
  if name not in TASKS:
    raise ValueError(f"unknown env {name!r}; allowed: {sorted(TASKS)}")
  return MazeEnv(TASKS[name], make_config(TASKS[name], **overrides))


__all__ = ["make", "MazeEnv", "State", "EnvConfig", "Physics", "Task", "TASKS", "build_xml",
           "make_config", "MJX_PHYSICS", "MJX_BLOCK_PHYSICS", "REFERENCE_PHYSICS", "default_physics"]
