"""The maze tasks as `brax.envs.Env`s, for brax's trainers (SAC, PPO) and wrappers.

    env = envs.to_brax(envs.make("pointmaze"))        # or brax.envs.get_environment("hirl_pointmaze")
    make_policy, params, _ = brax.training.agents.sac.train.train(
        env, num_timesteps=..., episode_length=env.episode_length, wrap_env_fn=envs.brax_wrap)

What the adapter changes, and why:
- obs is the task's observation followed by the goal (as flat TD3's input here): brax's
  trainers see one vector.
- actions are in [-1, 1] (brax's policies end in tanh) and are scaled to the task's control
  range.
- `done` is always 0: the tasks have no terminal states, and the episode's time limit
  (docs/tasks.md §1.4) is brax's `EpisodeWrapper`'s, which marks it as `truncation`, so SAC and PPO
  bootstrap through it. The task's own step counter (in obs) and goal live in `info`.
- `pipeline_state` is the `mjx.Data`.

Use `brax_wrap` (not brax's `envs.training.wrap`) as the trainers' `wrap_env_fn`: brax's
auto-reset restores each env's first state, so every episode of an env slot would have the same
start and goal; `brax_wrap`'s auto-reset calls the task's reset with a fresh key instead, and in
eval mode it gives the eval goals round robin (env i gets goal i mod G), so per-goal success
is exact (`eval_metric_names`).
"""

from __future__ import annotations

import contextlib
import io
import logging

import jax
import jax.numpy as jnp

with contextlib.redirect_stdout(io.StringIO()):  # brax reports that optional warp is absent
  _log = logging.getLogger()
  _level = _log.level
  _log.setLevel(logging.CRITICAL)
  try:
    import brax.envs
    from brax.envs.base import Env, State, Wrapper
    from brax.envs.wrappers import training as brax_training
  finally:
    _log.setLevel(_level)

from envs.env import MazeEnv, State as TaskState


def _device_put_replicated(x, devices):
  """jax 0.10 removed `jax.device_put_replicated`, which brax 0.14.2's SAC and PPO still call
  once, to put the training state on each local device for `jax.pmap`. Stacking one copy per
  device is what it did; pmap shards the leading axis."""
  return jax.tree.map(lambda a: jnp.stack([jnp.asarray(a)] * len(devices)), x)


try:
  jax.device_put_replicated  # noqa: B018
except AttributeError:  # the pinned jax (pyproject.toml): give brax the function it calls
  jax.device_put_replicated = _device_put_replicated

PREFIX = "hirl_"  # registry names: hirl_antmaze, hirl_pointmaze, ...
_TASK_INFO = ("goal", "distance", "success", "step")


class BraxMazeEnv(Env):
  """A `MazeEnv` behind brax's `Env` interface (see the module docstring)."""

  def __init__(self, env: MazeEnv):
    self.env = env
    self._eval = env.config.mode == "eval"

  @property
  def observation_size(self) -> int:
    return self.env.observation_size + self.env.goal_size

  @property
  def action_size(self) -> int:
    return self.env.action_size

  @property
  def backend(self) -> str:
    return "mjx"

  @property
  def episode_length(self) -> int:
    return self.env.config.episode_length

  @property
  def eval_metric_names(self) -> tuple[str, ...]:
    """Per eval goal i: success_i, any_success_i, final_distance_i (at the episode's last step)
    and return_i. In an eval run with `brax_wrap`, goal i is in 1 of G envs, so the evaluator's
    `eval/episode_<name>` times G is that goal's mean."""
    if not self._eval:
      return ()
    return tuple(f"{m}_{i}" for i in range(len(self.env.eval_goals))
                 for m in ("success", "any_success", "final_distance", "return"))

  def reset(self, rng: jax.Array) -> State:
    """A fresh start and goal (the task's reset)."""
    return self._wrap(self.env.reset(rng), ever=None)

  def reset_to(self, rng: jax.Array, goal: jax.Array | None = None, lazy: bool = False) -> State:
    """A fresh start with `goal` (None: a fresh one); `lazy` skips `mjx.forward`
    (`MazeEnv.reset_lazy`: the same obs and info; `step` computes the rest)."""
    s = (self.env.reset_lazy if lazy else self.env.reset)(rng, goal)
    return self._wrap(s, ever=None)

  def control(self, action: jax.Array) -> jax.Array:
    """The task's action (its control range) for an adapter action in [-1, 1]."""
    lo, hi = self.env.action_low, self.env.action_high
    return lo + (jnp.clip(action, -1.0, 1.0) + 1.0) * 0.5 * (hi - lo)

  def step(self, state: State, action: jax.Array) -> State:
    ctrl = self.control(action)
    inner = TaskState(data=state.pipeline_state, obs=state.obs[: self.env.observation_size],
                      reward=state.reward, done=state.done > 0, metrics={},
                      info={k: state.info[k] for k in _TASK_INFO})
    nxt = self.env.step(inner, ctrl)
    s = self._wrap(nxt, ever=state.info["ever_success"])
    # brax's wrappers add their own entries to metrics and info (EvalWrapper's reward, ...)
    return s.replace(metrics={**state.metrics, **s.metrics}, info={**state.info, **s.info})

  def _wrap(self, s: TaskState, ever) -> State:
    ever = s.info["success"] if ever is None else ever | s.info["success"]
    info = {**{k: s.info[k] for k in _TASK_INFO}, "ever_success": ever}
    metrics = {"distance": s.info["distance"], "success": s.info["success"].astype(jnp.float32)}
    if self._eval:
      at_end = (s.info["step"] >= self.episode_length).astype(jnp.float32)
      for i, g in enumerate(self.env.eval_goals):
        on = jnp.all(s.info["goal"] == g).astype(jnp.float32)
        metrics[f"success_{i}"] = on * at_end * s.info["success"]
        metrics[f"any_success_{i}"] = on * at_end * ever
        metrics[f"final_distance_{i}"] = on * at_end * s.info["distance"]
        metrics[f"return_{i}"] = on * s.reward
    return State(pipeline_state=s.data, obs=jnp.concatenate([s.obs, s.info["goal"]]),
                 reward=s.reward, done=jnp.zeros(()), metrics=metrics, info=info)


def to_brax(env: MazeEnv) -> BraxMazeEnv:
  """`env` as a `brax.envs.Env` (see the module docstring)."""
  if not isinstance(env, MazeEnv):
    raise TypeError(f"to_brax: expected an envs.MazeEnv (from envs.make), got {type(env).__name__}")
  return BraxMazeEnv(env)


class _FreshVmap(Wrapper):
  """brax's VmapWrapper, with the eval goals dealt round robin in eval mode."""

  def reset(self, rng: jax.Array) -> State:
    base = self.env.unwrapped
    if isinstance(base, BraxMazeEnv) and base._eval:
      goals = base.env.eval_goals[jnp.arange(rng.shape[0]) % len(base.env.eval_goals)]
      return jax.vmap(base.reset_to)(rng, goals)
    return jax.vmap(self.env.reset)(rng)

  def step(self, state: State, action: jax.Array) -> State:
    return jax.vmap(self.env.step)(state, action)


class FreshAutoReset(Wrapper):
  """brax's AutoResetWrapper, but a finished episode restarts from the task's reset with a fresh
  key (a new start and goal), not from the env slot's first state."""

  def reset(self, rng: jax.Array) -> State:
    state = self.env.reset(rng)
    state.info["reset_key"] = jax.vmap(lambda k: jax.random.fold_in(k, 1))(rng)
    return state

  def step(self, state: State, action: jax.Array) -> State:
    if "steps" in state.info:
      state.info.update(steps=jnp.where(state.done > 0, jnp.zeros_like(state.info["steps"]),
                                        state.info["steps"]))
    state = state.replace(done=jnp.zeros_like(state.done))
    state = self.env.step(state, action)
    base = self.env.unwrapped
    keys = jax.vmap(jax.random.split)(state.info["reset_key"])
    done = state.done > 0

    def restart(state):
      if base._eval:  # an eval slot keeps its goal
        fresh = jax.vmap(lambda k, g: base.reset_to(k, g, lazy=True))(keys[:, 0],
                                                                     state.info["goal"])
      else:
        fresh = jax.vmap(lambda k: base.reset_to(k, lazy=True))(keys[:, 0])

      def pick(new, old):
        return jnp.where(done.reshape(done.shape + (1,) * (old.ndim - 1)), new, old)

      info = dict(state.info)
      for k in fresh.info:
        info[k] = pick(fresh.info[k], state.info[k])
      return state.replace(pipeline_state=jax.tree.map(pick, fresh.pipeline_state,
                                                       state.pipeline_state),
                           obs=pick(fresh.obs, state.obs), info=info)

    # Most steps end no episode: the resets and the select over every mjx.Data field then run
    # only when one does (a real branch, unless the wrapped env is itself vmapped).
    state = jax.lax.cond(jnp.any(done), restart, lambda s: s, state)
    return state.replace(info={**state.info, "reset_key": keys[:, 1]})


def brax_wrap(env: Env, episode_length: int = 1000, action_repeat: int = 1,
              randomization_fn=None) -> Wrapper:
  """brax's `envs.training.wrap` (vmap, episode, auto-reset) with `FreshAutoReset`; pass it as
  the trainers' `wrap_env_fn`."""
  if randomization_fn is not None:
    raise ValueError("brax_wrap: randomization_fn is not supported by the maze tasks")
  env = _FreshVmap(env)
  env = brax_training.EpisodeWrapper(env, episode_length, action_repeat)
  return FreshAutoReset(env)


def register(tasks=None) -> list[str]:
  """Registers each task with brax's registry as hirl_<task>, so that
  `brax.envs.get_environment("hirl_antmaze", **overrides)` returns `to_brax(envs.make(...))`.
  Returns the names registered."""
  import envs as _envs
  names = []
  for task in tasks or sorted(_envs.TASKS):
    brax.envs.register_environment(PREFIX + task,
                                   lambda task=task, **kw: to_brax(_envs.make(task, **kw)))
    names.append(PREFIX + task)
  return names


REGISTERED = register()  # importing this module (envs.to_brax does) fills brax's registry
