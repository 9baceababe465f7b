"""A run folder (what experiments/run.py writes) read back: its config, its checkpoints and its
trained policy.

    policy = hirl_jax.load_policy("runs/pointmaze-hiro", seed=0)
    carry = policy.init()
    action, carry = policy.act(carry, obs, goal)  # pure and jitted; one env, unbatched

For a hierarchy, `act` picks a subgoal with the high level every c steps and returns the low
level's action; `carry` holds the subgoal between calls (start each episode from `init()`).
A brax run's folder (algo=brax_sac, brax_ppo) loads the same way, through brax's own
checkpoint loader: `act` is brax's deterministic policy on the task's obs and goal, with its
[-1, 1] action scaled to the control range as `envs.to_brax` does. A `workers=N` run's folder
loads seed i from its own run folder, out/seed-i/ (which `load_policy` and `load_state` also
read directly, as the 1-seed run it is).
"""

from __future__ import annotations

import dataclasses
import functools
import os
from typing import Any, Callable

import jax
import jax.numpy as jnp

# The run folder's layout (experiments/run.py writes it; this module reads it back)
CONFIG = "config.yaml"  # the run's whole config, as composed
METRICS = "metrics.csv"  # one row per (evaluation step, seed, goal)
SUMMARY = "summary.json"  # results.summarize over the seeds
MACHINE = "machine.json"  # one entry per start of the run (run.py record_machine)
CHECKPOINTS = "checkpoints"  # orbax, a step per finished block (brax: seed_i/ per seed)


def seed_dir(out: str, s: int) -> str:
  """Seed s's own run folder under workers > 1 (an ordinary 1-seed run with only_seed=s)."""
  return os.path.join(out, f"seed-{s}")


def brax_seed_checkpoints(out: str, s: int) -> str:
  """Where brax's own checkpointer keeps seed s's checkpoints (algo=brax_sac, brax_ppo)."""
  return os.path.join(out, CHECKPOINTS, f"seed_{s}")


def latest_checkpoint(path: str):
  """The newest complete checkpoint's index in `path` (None if none). Orbax writes each into a
  temporary folder and renames it when complete, so a save cut short is not listed."""
  if not os.path.isdir(path):
    return None
  steps = [int(d) for d in os.listdir(path) if d.isdigit()
           and os.path.isdir(os.path.join(path, d))]
  return max(steps) if steps else None


def to_checkpoint(state) -> dict:
  """The state's leaves by index, without the zero-size ones (orbax cannot store those; some
  mjx.Data fields are empty)."""
  return {str(i): x for i, x in enumerate(jax.tree.leaves(state)) if x.size}


def from_checkpoint(manager, step, abstract_state):
  """Restores `to_checkpoint`'s dict into the structure of `abstract_state`."""
  import orbax.checkpoint as ocp
  leaves, treedef = jax.tree.flatten(abstract_state)
  target = {str(i): x for i, x in enumerate(leaves) if x.size}
  saved = manager.restore(step, args=ocp.args.StandardRestore(target))
  return jax.tree.unflatten(treedef, [saved[str(i)] if x.size else jnp.zeros(x.shape, x.dtype)
                                      for i, x in enumerate(leaves)])


# The version of the envs' defaults a run was made with (config.yaml's `env_defaults`; a
# config written before the key existed, session 36, is version 1). Each older version lists the
# envs.make overrides that rebuild, on today's envs, the physics its runs had.
ENV_DEFAULTS = 3
_MJX_SOLVER = {"solver": "mjx", "collision": "mjx", "iterations": 3}  # Maze before session 37
LEGACY_ENV_OVERRIDES = {
    # Maze at 0.02 s (sessions 1-35)
    1: {"antmaze": {"timestep": 0.02, "solref_timeconst": 0.02, **_MJX_SOLVER}},
    2: {"antmaze": _MJX_SOLVER},  # Maze at 0.01 s with MJX's solver and collision (session 36)
}
ENV_DEFAULTS_ALLOWED = ("1 (Maze at 0.02 s, runs made before session 36)",
                        "2 (Maze at 0.01 s with MJX's solver, session 36)",
                        f"{ENV_DEFAULTS} (today's defaults)")


def env_overrides_of(c: dict) -> dict:
  """The envs.make overrides a run's config stands for: its env_overrides on top of those that
  rebuild the defaults of its `env_defaults` version (1 where the key is absent)."""
  version = c.get("env_defaults", 1)
  if type(version) is not int or version not in (*LEGACY_ENV_OVERRIDES, ENV_DEFAULTS):
    raise ValueError(f"env_defaults={version!r}: allowed: {', '.join(ENV_DEFAULTS_ALLOWED)}")
  return {**LEGACY_ENV_OVERRIDES.get(version, {}).get(c["env"], {}),
          **dict(c.get("env_overrides") or {})}


def build_from_config(c: dict):
  """(env, Trainer, Hyper, n_blocks) from a run's config as a plain dict (config.yaml's keys:
  env, env_overrides, env_defaults, algo, steps, eval_every, eval_episodes, train, hyper).
  Values are taken as given (experiments/run.py checks them first); lists become tuples."""
  import envs
  from hirl_jax.learner import TD3Hyper
  from hirl_jax import algos
  from hirl_jax.train import Hyper, make_train

  train_kw = {k: tuple(v) if isinstance(v, list) else v for k, v in c["train"].items()}
  # configs written before HAC's critics had an initialisation offset (session 16) had none
  train_kw.setdefault("hac_q_init", None)
  hyper_kw = dict(c["hyper"])
  env = envs.make(c["env"], **env_overrides_of(c))
  blocks = -(-c["steps"] // c["eval_every"])  # the budget rounded up to whole eval blocks
  tc = algos.train_config(c["algo"], total_steps=blocks * c["eval_every"],
                          eval_every=c["eval_every"], eval_episodes=c["eval_episodes"], **train_kw)
  trainer = make_train(env, tc)
  hyper = Hyper(lo=TD3Hyper(**hyper_kw.pop("lo")), hi=TD3Hyper(**hyper_kw.pop("hi")), **hyper_kw)
  return env, trainer, hyper, blocks


# Config keys added after runs were written ((section, key), section None for a top-level
# key): a config.yaml without one was made with this value, the behaviour before the key
# existed. experiments/run.py's resume=true, pool.py and read_config read such a run as if it held the
# key at that value.
ADDED_KEYS = {("train", "student_init"): "fresh", (None, "env_defaults"): 1}
# Config keys that the algorithm's name now fixes (hirl_jax.algos: hiro_norelabel is
# Hiro(relabel=False)); older config.yaml files list them, always at the name's value.
REMOVED_KEYS = (("train", "relabel"), ("train", "multi_policy"))


def as_current(config: dict) -> dict:
  """`config` (a run's config.yaml as a dict) with any ADDED_KEYS it lacks at their old value
  and without REMOVED_KEYS."""
  out = {k: dict(v) if isinstance(v, dict) else v for k, v in config.items()}
  for section, k in REMOVED_KEYS:
    if isinstance(out.get(section), dict):
      out[section].pop(k, None)
  for (section, k), v in ADDED_KEYS.items():
    if section is None:
      out.setdefault(k, v)
    elif isinstance(out.get(section), dict) and k not in out[section]:
      out[section][k] = v
  return out


def read_config(out: str) -> dict:
  """OUT/config.yaml as a plain dict in today's form (as_current; ValueError if `out` holds no
  run)."""
  from omegaconf import OmegaConf
  path = os.path.join(out, CONFIG)
  if not os.path.exists(path):
    raise ValueError(f"{out!r} holds no run (no config.yaml)")
  return as_current(OmegaConf.to_container(OmegaConf.load(path)))


def load_state(out: str, step: int | None = None):
  """(env, Trainer, TrainState with a leading seed axis, checkpoint index) of a run folder's
  checkpoint `step` (None: the last)."""
  import orbax.checkpoint as ocp
  c = read_config(out)
  if str(c["algo"]).startswith("brax_"):
    raise ValueError(f"{out!r}: algo={c['algo']} is brax's; its checkpoints hold brax's "
                     f"parameters, not a TrainState (hirl_jax.load_policy loads its policy)")
  if c.get("workers", 1) > 1:
    raise ValueError(f"{out!r} is a workers={c['workers']} run: each seed's checkpoints are in "
                     f"its own run folder, {os.path.join(out, 'seed-<i>')} (load_state that; "
                     f"load_policy({out!r}, seed=i) does)")
  env, trainer, hyper, _ = build_from_config(c)
  ckpt = os.path.abspath(os.path.join(out, CHECKPOINTS))
  step = latest_checkpoint(ckpt) if step is None else step
  if step is None:
    raise ValueError(f"{out!r} holds no complete checkpoint")
  keys = jax.random.split(jax.random.PRNGKey(c["seed"]), c["seeds"])
  if c.get("only_seed") is not None:  # one seed of a workers=N run: its state holds that seed
    keys = keys[c["only_seed"]:c["only_seed"] + 1]
  abstract = jax.eval_shape(jax.vmap(trainer.init, in_axes=(0, None)), keys, hyper)
  with ocp.CheckpointManager(ckpt) as m:
    state = from_checkpoint(m, step, abstract)
  return env, trainer, state, step


@dataclasses.dataclass(frozen=True)
class Policy:
  """A trained policy: `act(carry, obs, goal) -> (action, carry)`, jitted, one env; `init()`
  is the carry at an episode's start. `env` is the run's task; `trainer` and `state` (this
  seed's TrainState) are there for anything more (a brax run: no trainer, and brax's
  parameters as the state)."""

  act: Callable
  init: Callable
  env: Any
  trainer: Any
  state: Any
  seed: int
  checkpoint: int

  @property
  def hierarchical(self) -> bool:
    """Whether `act` picks subgoals (`carry.subgoal`); a flat or brax policy does not."""
    return self.trainer is not None and self.trainer.cfg.hierarchical


def load_policy(out: str, seed: int = 0, step: int | None = None) -> Policy:
  """The noise-free policy of seed `seed` at a run folder's checkpoint `step` (None: the
  last); see the module docstring."""
  c = read_config(out)
  if str(c["algo"]).startswith("brax_"):
    return _load_brax_policy(out, c, seed, step)
  if c.get("workers", 1) > 1:  # a workers=N run: seed i is its own run in out/seed-i
    _check_seed(out, seed, c["seeds"])
    return dataclasses.replace(load_policy(seed_dir(out, seed), 0, step),
                               seed=seed)
  env, trainer, state, step = load_state(out, step)
  _check_seed(out, seed, jax.tree.leaves(state)[0].shape[0])
  st = jax.tree.map(lambda x: x[seed], state)
  # the parameters are an argument, not constants baked into the program: every seed and
  # checkpoint of a config shares one compiled `act`
  act = functools.partial(jax.jit(trainer.policy_step), st)
  return Policy(act=act, init=trainer.policy_init, env=env, trainer=trainer, state=st,
                seed=seed, checkpoint=step)


def _check_seed(out: str, seed: int, seeds: int) -> None:
  if not 0 <= seed < seeds:
    raise ValueError(f"seed={seed}: the run in {out!r} has seeds 0..{seeds - 1}")


def brax_checkpoints(folder: str, algo: str) -> list[int]:
  """The env steps of the complete checkpoints of brax's `algo` (brax_sac, brax_ppo) in
  `folder`: brax names each folder by its step and writes its network config last."""
  if not os.path.isdir(folder):
    return []
  config = f"{algo.removeprefix('brax_')}_network_config.json"
  return sorted(int(d) for d in os.listdir(folder)
                if d.isdigit() and os.path.exists(os.path.join(folder, d, config)))


def _load_brax_policy(out: str, c: dict, seed: int, step: int | None) -> Policy:
  import envs
  from hirl_jax.train import PolicyCarry
  _check_seed(out, seed, c["seeds"])
  folder = brax_seed_checkpoints(out, seed)
  steps = brax_checkpoints(folder, c["algo"])
  if not steps or (step is not None and step not in steps):
    raise ValueError(f"{folder!r} holds no complete brax checkpoint"
                     + (f" at step {step} (it has {steps})" if steps and step is not None else ""))
  step = steps[-1] if step is None else step
  from unittest import mock

  from brax.training import checkpoint, networks
  if c["algo"] == "brax_sac":
    from brax.training.agents.sac import checkpoint as agent_checkpoint
    from brax.training.agents.sac import networks as agent_networks
    factory = agent_networks.make_sac_networks
  else:
    from brax.training.agents.ppo import checkpoint as agent_checkpoint
    from brax.training.agents.ppo import networks as agent_networks
    factory = agent_networks.make_ppo_networks
  # what brax's agent load_policy does, with the parameters loaded once and kept. brax 0.14.2
  # saves an unset kernel init (PPO's mean_kernel_init_fn=None) as null and then looks null up
  # among its initializers when loading: map it back to None, the default.
  path = os.path.join(folder, f"{step:012d}")
  with mock.patch.dict(networks.KERNEL_INITIALIZER, {None: None}):
    config = agent_checkpoint.load_config(path)
  params = agent_checkpoint.load(path)
  nets = checkpoint.get_network(config, factory)
  inference = agent_networks.make_inference_fn(nets)(params, deterministic=True)
  env = envs.make(c["env"], **env_overrides_of(c))
  adapter = envs.to_brax(env)

  @jax.jit
  def act(carry: PolicyCarry, obs: jax.Array, goal: jax.Array):
    a, _ = inference(jnp.concatenate([obs, goal], axis=-1), jax.random.PRNGKey(0))
    return adapter.control(a), carry.replace(t=carry.t + 1)

  def init() -> PolicyCarry:
    return PolicyCarry(t=jnp.zeros((), jnp.int32), subgoal=jnp.zeros((0,), jnp.float32),
                       prev_obs=jnp.zeros((env.observation_size,), jnp.float32))

  return Policy(act=act, init=init, env=env, trainer=None, state=params, seed=seed,
                checkpoint=step)
