"""A test double for the trainer's mechanics tests: the point maze with MJX's physics step
replaced by MuJoCo's Euler step for the point mass alone, and no walls.

Why: every trainer program compiles the env step twice (collection and evaluation), and MJX's
pipeline is about half of a tiny trainer program's compile time (a tiny HiRL block: 81-93 s on
the point maze, 41 s on this double; docs/ci-profile.md). The
tests that use this double check the trainer (vmap, sharding, phases, merges, update counts,
relabeling, buffers, fault handling), not the physics: the physics is tested against MuJoCo C
in test_faithful.py and test_envs.py, and the learning tests (test_schedules.py runs the runner's
own build of the real point maze) and the ant smoke run train on the real MJX envs.

`free_point_maze()` makes `envs.make("pointmaze")` build the double, so that code which builds
its env by name (experiments/run.py, hirl_jax.load_policy, rendering) runs on it; test_run.py's
tiny run does. `python tests/doubles.py ARGS` is `python experiments/run.py ARGS` that way.
"""

import contextlib
import sys

import jax.numpy as jnp

import envs
from envs import TASKS, MazeEnv, make_config


class FreePointMaze(MazeEnv):
  """`envs.make("pointmaze", **overrides)` but for the physics: each physics step is MuJoCo's
  semi-implicit Euler step with implicit joint damping (the point maze's integrator) for the
  point mass alone, m dv/dt = gear u - damping v on each slide joint (envs/maze.py), in closed
  form. No contacts: the point passes through walls. Reset, observations, goals, reward,
  success and the time limit are the env's own. tests/test_doubles.py checks it against
  MuJoCo C's step away from the walls."""

  def __init__(self, **overrides):
    super().__init__(TASKS["pointmaze"], make_config(TASKS["pointmaze"], **overrides))
    m, p = self.mj_model, self.config.physics
    if (p.integrator, p.eulerdamp) != ("Euler", True):
      raise ValueError(f"FreePointMaze implements Euler with implicit damping, not "
                       f"integrator={p.integrator!r}, eulerdamp={p.eulerdamp}")
    self._h = float(m.opt.timestep)
    self._mass = float(m.body_mass[1])
    self._damping = jnp.asarray(m.dof_damping[:2], jnp.float32)
    self._gear = jnp.asarray(m.actuator_gear[:2, 0], jnp.float32)

  def _physics_step(self, data):
    h, v = self._h, data.qvel[:2]
    force = self._gear * data.ctrl[:2] - self._damping * v
    v1 = v + h * force / (self._mass + h * self._damping)  # (M + h D)^-1 M qacc, M diagonal
    return data.replace(qpos=data.qpos.at[:2].add(h * v1), qvel=data.qvel.at[:2].set(v1),
                        time=data.time + h)


@contextlib.contextmanager
def free_point_maze():
  """Within it, `envs.make("pointmaze", **overrides)` is `FreePointMaze(**overrides)`; every
  other name is `envs.make`'s own."""
  real = envs.make

  def make(name, **overrides):
    return FreePointMaze(**overrides) if name == "pointmaze" else real(name, **overrides)

  envs.make = make
  try:
    yield
  finally:
    envs.make = real


if __name__ == "__main__":  # experiments/run.py's command line, on the double
  from experiments import run
  with free_point_maze():
    sys.exit(run.main(sys.argv[1:]))
