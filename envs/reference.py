"""MuJoCo C rollouts of the reference physics, to check the MJX models against.

Starts and actions come from the caller, so both simulators see exactly the same inputs.
"""

from __future__ import annotations

import jax
import mujoco
import numpy as np
from scipy import stats

from envs.env import REFERENCE_PHYSICS, MazeEnv
from envs.maze import build_xml


def reference_model(env: MazeEnv) -> mujoco.MjModel:
  """The same task as `env`, built with HIRO's layout, RK4 at 0.02 s and every geom colliding."""
  return mujoco.MjModel.from_xml_string(build_xml(env.task, REFERENCE_PHYSICS))


def random_inputs(env: MazeEnv, key: jax.Array, n: int, steps: int,
                  compiler_options: dict | None = None):
  """`n` start states drawn by `env.reset_lazy` (`env.reset`'s qpos, qvel, obs and info without
  its `mjx.forward`, which compiles as long as a step does) and uniform random action sequences.
  `compiler_options` go to `jax.jit` (the tests compile these short programs unoptimised)."""
  k_reset, k_act = jax.random.split(key)
  states = jax.jit(jax.vmap(env.reset_lazy), compiler_options=compiler_options)(
      jax.random.split(k_reset, n))  # eager: minutes
  actions = jax.random.uniform(k_act, (n, steps, env.action_size),
                               minval=env.action_low, maxval=env.action_high)
  return states, actions


# tests/test_faithful.py's comparison: 64 starts of 100 control steps each (see its docstring)
REF_N, REF_STEPS = 64, 100

_ROLLOUTS: dict[int, tuple[MazeEnv, object]] = {}  # id(env) -> (env, its jitted rollout)


def rollout_mjx(env: MazeEnv, states, actions, obs: bool = False):
  """Robot x, y, z after every control step: (n, steps, 3), and with `obs` also the
  observations after every step, (n, steps, obs size). One compiled rollout per env, whichever
  is asked for."""
  if id(env) not in _ROLLOUTS:
    def one(state, acts):
      def body(s, a):
        s = env.step(s, a)
        return s, (env.position(s), s.obs)
      return jax.lax.scan(body, state, acts)[1]
    _ROLLOUTS[id(env)] = (env, jax.jit(jax.vmap(one)))
  pos, observed = _ROLLOUTS[id(env)][1](states, actions)
  return (np.asarray(pos), np.asarray(observed)) if obs else np.asarray(pos)


def place(states, xy, vxy=None):
  """`states` with rollout i's robot moved by xy[i % len(xy)] (its reset noise kept) and, with
  `vxy`, given the extra horizontal velocity vxy[i % len(xy)]."""
  n = states.data.qpos.shape[0]
  pick = np.arange(n) % len(xy)
  shift = np.zeros(states.data.qpos.shape, np.float32)
  shift[:, :2] = np.asarray(xy, np.float32)[pick]
  push = np.zeros(states.data.qvel.shape, np.float32)
  if vxy is not None:
    push[:, :2] = np.asarray(vxy, np.float32)[pick]
  return states.replace(data=states.data.replace(qpos=states.data.qpos + shift,
                                                 qvel=states.data.qvel + push))


def rollout_c(model: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray, actions: np.ndarray,
              frame_skip: int = 5, touching: tuple[str, ...] = ()):
  """The same as `rollout_mjx`, in MuJoCo C; qpos/qvel rows are copied into the leading state.
  With `touching` (geom name prefixes), also the number of control steps in each rollout after
  which the robot was in contact with one of those geoms: returns (positions, counts)."""
  n, steps, _ = actions.shape
  data = mujoco.MjData(model)
  out = np.zeros((n, steps, 3))
  counts = np.zeros(n, int)
  torso = model.body("torso").id
  robot = {g for g in range(model.ngeom) if model.geom_bodyid[g] != 0
           and model.body(model.geom_bodyid[g]).name != "block"}
  target = ({g for g in range(model.ngeom) if model.geom(g).name.startswith(touching)}
            if touching else set())
  for i in range(n):
    mujoco.mj_resetData(model, data)
    data.qpos[: qpos.shape[1]] = qpos[i]
    data.qvel[: qvel.shape[1]] = qvel[i]
    mujoco.mj_forward(model, data)
    for t in range(steps):
      data.ctrl[:] = actions[i, t]
      mujoco.mj_step(model, data, nstep=frame_skip)
      out[i, t] = data.xpos[torso]
      if target:
        pairs = {(int(c.geom1), int(c.geom2)) for c in data.contact[: data.ncon]}
        counts[i] += any((a in robot and b in target) or (b in robot and a in target)
                         for a, b in pairs)
  return (out, counts) if touching else out


def compare(name: str, key: jax.Array, n: int = REF_N, steps: int = REF_STEPS, **overrides):
  """Torso trajectories of `name` (MJX, with `overrides`) and of the reference, same inputs."""
  from envs import make
  env = make(name, **overrides)
  states, actions = random_inputs(env, key, n, steps)
  mjx_pos = rollout_mjx(env, states, actions)
  ref = reference_model(env)
  ref_skip = round(env.dt / ref.opt.timestep)  # same control period, reference timestep
  c_pos = rollout_c(ref, np.asarray(states.data.qpos), np.asarray(states.data.qvel),
                    np.asarray(actions, dtype=np.float64), ref_skip)
  return mjx_pos, c_pos


ALPHA, HEIGHT_TOL = 0.01, 0.03  # tests/test_faithful.py explains both


def summary_stats(pos: np.ndarray) -> dict:
  """Per-rollout statistics of torso trajectories (n, steps, 3), and the overall mean height."""
  return {"displacement": np.linalg.norm(pos[:, -1, :2] - pos[:, 0, :2], axis=1),
          "path length": np.linalg.norm(np.diff(pos[:, :, :2], axis=1), axis=2).sum(1),
          "final height": pos[:, -1, 2], "mean height": pos[:, :, 2].mean()}


def agreement(a: np.ndarray, b: np.ndarray) -> dict:
  """KS p-values of the per-rollout statistics, and the mean heights, of `a` against `b`."""
  sa, sb = summary_stats(a), summary_stats(b)
  out = {k: stats.ks_2samp(sa[k], sb[k]).pvalue
         for k in ("displacement", "path length", "final height")}
  out["mean height"] = (float(sa["mean height"]), float(sb["mean height"]))
  return out


def disagreements(a: np.ndarray, b: np.ndarray) -> list[str]:
  """Why trajectories `a` and `b` do not look like the same physics; [] if they do."""
  agr = agreement(a, b)
  out = [f"{k}: KS p={p:.4f}" for k, p in agr.items() if k != "mean height" and p < ALPHA]
  ha, hb = agr["mean height"]
  if abs(ha - hb) > HEIGHT_TOL:
    out.append(f"mean height {ha:.3f} vs {hb:.3f}")
  return out
