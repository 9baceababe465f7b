"""The maze environments: pure `reset(key)` / `step(state, action)` over `mujoco.mjx`.

Follows mujoco_playground's `MjxEnv`/`State` conventions; knows physics and tasks, nothing of learning.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
from typing import Any

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct

with contextlib.redirect_stdout(io.StringIO()):  # mjx prints that the optional warp backend is absent
  from mujoco import mjx

from envs import collision, mujoco_c, solver
from envs.maze import Physics, build_xml
from envs.tasks import MULTI_GOALS, Task


@struct.dataclass
class State:
  """One environment's state. `info` holds at least goal, distance, success and step."""

  data: mjx.Data
  obs: jax.Array
  reward: jax.Array
  done: jax.Array
  metrics: dict[str, jax.Array] = struct.field(default_factory=dict)
  info: dict[str, Any] = struct.field(default_factory=dict)


# The physics `envs.make` uses: built for MJX and checked against REFERENCE_PHYSICS by
# tests/test_faithful.py (docs/deviations.md says what differs and why).
MJX_PHYSICS = Physics(
    layout="pairs", integrator="Euler", iterations=3, ls_iterations=4, max_contact_points=8,
    wall_geoms="torso_ankles")
# The ant on Maze: Euler at 0.01 s (10 physics steps per control step), with the contact and limit
# time constant MuJoCo uses at 0.02 s (0.04). At 0.02 s Euler reads random-action rollouts like
# the reference, but a trained ant flips onto its back two to three times as often as under the
# reference's RK4 (the same policies and starts in MuJoCo C: 566 of 1,500 episodes against RK4's
# 312, five 1.5M checkpoints); at 0.01 s it flips as rarely as under RK4 (264) at half RK4's cost.
# Since env_defaults=3 its contacts are solved to convergence by envs/solver.py (Newton steps until
# exact, 16 at most, as on Push and Fall; MJX's solver stopped after 3), and its torso and ankles
# meet the walls through envs/collision.py's closed-form sphere- and capsule-box contacts: `fast`'s
# training 1.25x faster on two cores (benchmarks/config_ab.py), its physics alone 1.5x on one
# core but about the same on two (benchmarks/physics_ab.py; docs/deviations.md).
MJX_ANT_PHYSICS = dataclasses.replace(
    MJX_PHYSICS, timestep=0.01, solref_timeconst=0.04, iterations=16, solver="newton_exact",
    collision="closed_form")
# A movable block (Push, Fall) makes every contact stiffer (solimp 0.995), and Euler at 0.02 s
# then lets the ant jitter: 9 % more torso path than the reference in 10 s, and 3 % at 1/60 s.
# Euler at 1/70 s (7 physics steps per control step), with the contact time constant MuJoCo
# uses at 0.02 s (0.04), matches it as closely as 0.0125 s does (256 rollouts: path length
# within 0.5 %). The stiff contacts need up to 8 Newton steps (with MJX's 6, a rare standing ant
# is thrown up by 0.9), so these tasks solve with envs/solver.py, which stops each env's Newton
# steps once they are exact (16 at most), and collide with envs/collision.py's closed-form box
# contacts; joint damping is explicit, as in the reference's RK4. Box-box adds 4 contacts.
MJX_BLOCK_PHYSICS = dataclasses.replace(
    MJX_PHYSICS, timestep=0.1 / 7, solref_timeconst=0.04, iterations=16, ls_iterations=4,
    max_contact_points=12, solver="newton_exact", collision="closed_form", eulerdamp=False)
# docs/tasks.md §1.1 as HIRO builds it: RK4 at 0.02 s, one box per cell, every ant geom colliding.
REFERENCE_PHYSICS = Physics()


@dataclasses.dataclass(frozen=True)
class EnvConfig:
  """Everything `envs.make` can override. Physics fields are given flat (e.g. integrator="RK4")."""

  physics: Physics | None = None  # None: the task's MJX default (`default_physics`)
  control_dt: float = 0.1  # seconds per control step: 5 physics steps at the reference's 0.02 s
  episode_length: int = 500
  success_radius: float = 5.0
  multi_goal: bool = False  # docs/tasks.md §1.4 "multi" training goals for antpush / antfall
  mode: str = "train"  # "train": training goals; "eval": one of the task's eval goals per reset
  reset_qpos_noise: float = 0.1  # qpos += U(-a, a) on the robot's joints
  reset_qvel_noise: float = 0.1  # qvel += a N(0, 1) on the robot's dofs
  # "dense": docs/tasks.md §1.4's -||pos - goal||. "sparse" (not in the reference; docs/deviations.md): -1 per
  # step until within success_radius, then 0, a check task where only exploration finds the goal.
  reward: str = "dense"


class MazeEnv:
  """A maze task on MJX. Build with `envs.make(name, **overrides)`."""

  def __init__(self, task: Task, config: EnvConfig = EnvConfig()):
    if config.multi_goal:
      if task.name not in MULTI_GOALS:
        raise ValueError(f"multi_goal=True: task {task.name!r} has no multi-goal variant; "
                         f"allowed for: {sorted(MULTI_GOALS)}")
      task = task.with_multi_goals(*MULTI_GOALS[task.name])
    if config.mode not in ("train", "eval"):
      raise ValueError(f"mode={config.mode!r}; allowed: 'train', 'eval'")
    if config.reward not in ("dense", "sparse"):
      raise ValueError(f"reward={config.reward!r}; allowed: 'dense', 'sparse'")
    if config.physics is None:
      config = dataclasses.replace(config, physics=default_physics(task))
    skip = config.control_dt / config.physics.timestep
    if config.control_dt <= 0 or abs(skip - round(skip)) > 1e-6:
      raise ValueError(f"control_dt={config.control_dt} must be a positive multiple of "
                       f"timestep={config.physics.timestep}")
    self.frame_skip = int(round(skip))
    self.task, self.config = task, config
    if config.physics.solver not in ("mjx", "newton_exact"):
      raise ValueError(f"solver={config.physics.solver!r}; allowed: 'mjx', 'newton_exact'")
    if config.physics.backend not in ("mjx", "mujoco_c"):
      raise ValueError(f"backend={config.physics.backend!r}; allowed: 'mjx', 'mujoco_c'")
    self.mj_model = mujoco.MjModel.from_xml_string(build_xml(task, config.physics))
    if config.physics.solver_compact < 1:
      raise ValueError(f"solver_compact={config.physics.solver_compact}; allowed: an int >= 1")
    on_mjx = config.physics.backend == "mjx"
    if on_mjx and config.physics.solver == "newton_exact":
      solver.check_supported(self.mj_model)
    if config.physics.collision not in ("mjx", "closed_form"):
      raise ValueError(f"collision={config.physics.collision!r}; allowed: 'mjx', 'closed_form'")
    if on_mjx and config.physics.collision == "closed_form":
      collision.check_supported(self.mj_model)
    self._c_stepper = None if on_mjx else mujoco_c.Stepper(self.mj_model, self.frame_skip)
    self.mjx_model = mjx.put_model(self.mj_model)
    self._data0 = mjx.make_data(self.mjx_model)
    # The robot is built first, so its qpos/qvel lead the state vectors; the block's follow.
    self._robot_nq = 15 if task.robot == "ant" else 2
    self._robot_nv = 14 if task.robot == "ant" else 2
    self._ctrl_range = jnp.asarray(self.mj_model.actuator_ctrlrange)
    forward = mujoco.MjData(self.mj_model)
    mujoco.mj_forward(self.mj_model, forward)
    self._point_z = float(forward.xpos[1, 2])  # the point mass slides in x, y at a fixed height
    self.eval_goal_names = task.eval_goal_names
    self.eval_goals = jnp.asarray([g for _, g in task.eval_goals], dtype=jnp.float32)

  # MjxEnv-style attributes ------------------------------------------------------------------
  @property
  def observation_size(self) -> int:
    return self._robot_nq + self._robot_nv + 1

  @property
  def action_size(self) -> int:
    return self.mj_model.nu

  @property
  def goal_size(self) -> int:
    return self.task.goal_dims

  @property
  def dt(self) -> float:
    return self.mj_model.opt.timestep * self.frame_skip

  @property
  def action_low(self) -> jax.Array:
    return self._ctrl_range[:, 0]

  @property
  def action_high(self) -> jax.Array:
    return self._ctrl_range[:, 1]

  # Pure functions ---------------------------------------------------------------------------
  def sample_goal(self, key: jax.Array) -> jax.Array:
    """A goal from the training distribution (or, in eval mode, one of the eval goals)."""
    t = self.task
    if self.config.mode == "eval":
      return self.eval_goals[jax.random.randint(key, (), 0, len(self.eval_goals))]
    if t.train_goal is not None:
      return jnp.asarray(t.train_goal, dtype=jnp.float32)
    lo, hi = jnp.asarray(t.train_goal_low), jnp.asarray(t.train_goal_high)
    return jax.random.uniform(key, lo.shape, minval=lo, maxval=hi)

  def reset(self, key: jax.Array, goal: jax.Array | None = None) -> State:
    """Fresh start noise and a fresh goal (or `goal`, e.g. one of `eval_goals`) on every call."""
    return self._reset(key, goal, forward=True)

  def reset_lazy(self, key: jax.Array, goal: jax.Array | None = None) -> State:
    """`reset` without `mjx.forward`: the same qpos, qvel, obs and info, but the derived fields
    of `data` (xpos, contacts, ...) are not computed. `step` recomputes them first, so the
    trajectory is the same as after `reset`; the trainer uses this to compile one physics
    pipeline less per call site."""
    return self._reset(key, goal, forward=False)

  def _reset(self, key, goal, forward: bool) -> State:
    k_goal, k_pos, k_vel = jax.random.split(key, 3)
    nq, nv = self._robot_nq, self._robot_nv
    qpos = jnp.asarray(self.mj_model.qpos0)
    qpos = qpos.at[:nq].add(jax.random.uniform(
        k_pos, (nq,), minval=-self.config.reset_qpos_noise, maxval=self.config.reset_qpos_noise))
    if self.task.robot == "ant":  # keep the free joint's quaternion a unit quaternion
      qpos = qpos.at[3:7].set(qpos[3:7] / jnp.linalg.norm(qpos[3:7]))
    qvel = jnp.zeros(self.mj_model.nv).at[:nv].set(
        self.config.reset_qvel_noise * jax.random.normal(k_vel, (nv,)))
    data = self._data0.replace(qpos=qpos, qvel=qvel)
    if forward:
      data = mjx.forward(self.mjx_model, data)
    goal = self.sample_goal(k_goal) if goal is None else jnp.asarray(goal, dtype=jnp.float32)
    step = jnp.zeros((), jnp.int32)
    dist = self._distance(data, goal)
    info = {"goal": goal, "distance": dist, "success": dist < self.config.success_radius,
            "step": step}
    return State(data=data, obs=self._obs(data, step), reward=jnp.zeros(()),
                 done=jnp.zeros((), bool), metrics={}, info=info)

  def step(self, state: State, action: jax.Array) -> State:
    """One control step: `frame_skip` physics steps, the task reward (-||pos - goal||, or with
    reward="sparse" -1 outside success_radius and 0 inside), `episode_length` steps' limit."""
    ctrl = jnp.clip(action, self.action_low, self.action_high)
    if self._c_stepper is not None:
      data = mujoco_c.physics_step(self._c_stepper, state.data, ctrl)
    else:
      data = state.data.replace(ctrl=ctrl)
      data = jax.lax.fori_loop(0, self.frame_skip, lambda _, d: self._physics_step(d), data)
    step = state.info["step"] + 1
    goal = state.info["goal"]
    dist = self._distance(data, goal)
    success = dist < self.config.success_radius
    info = {**state.info, "distance": dist, "success": success, "step": step}
    reward = -dist if self.config.reward == "dense" else success.astype(dist.dtype) - 1.0
    # The time limit ends the episode but is not a terminal state (docs/tasks.md §1.4): `done` marks it.
    return state.replace(data=data, obs=self._obs(data, step), reward=reward,
                         done=step >= self.config.episode_length, info=info)

  def _physics_step(self, data: mjx.Data) -> mjx.Data:
    p = self.config.physics
    with collision.patched() if p.collision == "closed_form" else contextlib.nullcontext():
      if p.solver == "newton_exact":
        return solver.step(self.mjx_model, data, p.iterations, p.solver_compact)
      return mjx.step(self.mjx_model, data)

  def _obs(self, data: mjx.Data, step: jax.Array) -> jax.Array:
    # docs/tasks.md §1.2: qpos[0:15], qvel[0:14], step x 0.001; the block's pose is not observed.
    return jnp.concatenate([data.qpos[: self._robot_nq], data.qvel[: self._robot_nv],
                            (0.001 * step)[None].astype(data.qpos.dtype)])

  def _distance(self, data: mjx.Data, goal: jax.Array) -> jax.Array:
    return jnp.linalg.norm(data.qpos[: self.task.goal_dims] - goal)

  def position(self, state: State) -> jax.Array:
    """The robot's x, y, z (the point mass reports its fixed height)."""
    if self.task.robot == "ant":
      return state.data.qpos[:3]
    return jnp.concatenate([state.data.qpos[:2], jnp.full((1,), self._point_z, jnp.float32)])


def _field_names(cls) -> list[str]:
  return [f.name for f in dataclasses.fields(cls)]


def default_physics(task: Task) -> Physics:
  """The MJX physics a task gets unless overridden."""
  if task.block_axes:
    return MJX_BLOCK_PHYSICS
  return MJX_ANT_PHYSICS if task.robot == "ant" else MJX_PHYSICS


def make_config(task: Task, **overrides) -> EnvConfig:
  """EnvConfig from flat overrides; physics fields may be given by name (integrator="RK4"), on
  top of `physics`: a `Physics`, "default" (the task's MJX default) or "reference" (the reference's
  physics, `REFERENCE_PHYSICS`; with backend="mujoco_c" it trains at MuJoCo C's speed)."""
  env_keys = [k for k in _field_names(EnvConfig) if k != "physics"]
  phys_keys = _field_names(Physics)
  unknown = sorted(set(overrides) - set(env_keys) - set(phys_keys) - {"physics"})
  if unknown:
    raise ValueError(f"unknown env override(s) {unknown}; allowed: {sorted(env_keys + phys_keys)}")
  defaults = {**{k: getattr(EnvConfig(), k) for k in env_keys},
              **{k: getattr(default_physics(task), k) for k in phys_keys}}
  for k, v in overrides.items():
    want = type(defaults.get(k, v))
    ok = isinstance(v, want) and not (want is not bool and isinstance(v, bool))
    ok = ok or (want is float and isinstance(v, int) and not isinstance(v, bool))
    if not ok:
      raise ValueError(f"env override {k}={v!r}: expected {want.__name__}")
  physics = overrides.pop("physics", None) or default_physics(task)
  if isinstance(physics, str):  # a preset by name, as a run's config can give it
    presets = {"default": default_physics(task), "reference": REFERENCE_PHYSICS}
    if physics not in presets:
      raise ValueError(f"env override physics={physics!r}; allowed: a Physics, or one of "
                       f"{sorted(presets)}")
    physics = presets[physics]
  physics = dataclasses.replace(physics, **{k: overrides.pop(k) for k in phys_keys if k in overrides})
  return EnvConfig(physics=physics, **overrides)
