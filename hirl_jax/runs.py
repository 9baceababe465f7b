"""A run folder (what experiments/run.py writes) read back: its config, its checkpoints and its
trained policy.

    policy = hirl_jax.load_policy("runs/pointmaze-hiro", seed=0)
    carry = policy.init()
    action, carry = policy.act(carry, obs, goal)  # pure and jitted; one env, unbatched

For a hierarchy, `act` picks a subgoal with the high level every c steps and returns the low
level's action; `carry` holds the subgoal between calls (start each episode from `init()`).
"""

from __future__ import annotations

import dataclasses
import functools
import os
from typing import Any, Callable

import jax
import jax.numpy as jnp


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


def build_from_config(c: dict):
  """(env, Trainer, Hyper, n_blocks) from a run's config as a plain dict (config.yaml's keys:
  env, env_overrides, algo, steps, eval_every, eval_episodes, train, hyper). Values are taken
  as given (experiments/run.py checks them first); lists become tuples."""
  import envs
  from hirl_jax.agent import TD3Hyper
  from hirl_jax.train import Hyper, TrainConfig, make_train

  train_kw = {k: tuple(v) if isinstance(v, list) else v for k, v in c["train"].items()}
  hyper_kw = dict(c["hyper"])
  env = envs.make(c["env"], **dict(c.get("env_overrides") or {}))
  blocks = -(-c["steps"] // c["eval_every"])  # the budget rounded up to whole eval blocks
  tc = TrainConfig(algo=c["algo"], total_steps=blocks * c["eval_every"],
                   eval_every=c["eval_every"], eval_episodes=c["eval_episodes"], **train_kw)
  trainer = make_train(env, tc)
  hyper = Hyper(lo=TD3Hyper(**hyper_kw.pop("lo")), hi=TD3Hyper(**hyper_kw.pop("hi")), **hyper_kw)
  return env, trainer, hyper, blocks


def read_config(out: str) -> dict:
  """OUT/config.yaml as a plain dict (ValueError if `out` holds no run)."""
  from omegaconf import OmegaConf
  path = os.path.join(out, "config.yaml")
  if not os.path.exists(path):
    raise ValueError(f"{out!r} holds no run (no config.yaml)")
  return OmegaConf.to_container(OmegaConf.load(path))


def load_state(out: str, step: int | None = None):
  """(env, Trainer, TrainState with a leading seed axis, checkpoint index) of a run folder's
  checkpoint `step` (None: the last)."""
  import orbax.checkpoint as ocp
  c = read_config(out)
  if str(c["algo"]).startswith("brax_"):
    raise ValueError(f"{out!r}: algo={c['algo']} is brax's; its checkpoints are brax's "
                     f"(brax.training.checkpoint.load_policy on {out}/checkpoints/seed_<i>)")
  env, trainer, hyper, _ = build_from_config(c)
  ckpt = os.path.abspath(os.path.join(out, "checkpoints"))
  step = latest_checkpoint(ckpt) if step is None else step
  if step is None:
    raise ValueError(f"{out!r} holds no complete checkpoint")
  keys = jax.random.split(jax.random.PRNGKey(c["seed"]), c["seeds"])
  abstract = jax.eval_shape(jax.vmap(trainer.init, in_axes=(0, None)), keys, hyper)
  with ocp.CheckpointManager(ckpt) as m:
    state = from_checkpoint(m, step, abstract)
  return env, trainer, state, step


@dataclasses.dataclass(frozen=True)
class Policy:
  """A trained policy: `act(carry, obs, goal) -> (action, carry)`, jitted, one env; `init()`
  is the carry at an episode's start. `env` is the run's task; `trainer` and `state` (this
  seed's TrainState) are there for anything more."""

  act: Callable
  init: Callable
  env: Any
  trainer: Any
  state: Any
  seed: int
  checkpoint: int


def load_policy(out: str, seed: int = 0, step: int | None = None) -> Policy:
  """The noise-free policy of seed `seed` at a run folder's checkpoint `step` (None: the
  last); see the module docstring."""
  env, trainer, state, step = load_state(out, step)
  seeds = jax.tree.leaves(state)[0].shape[0]
  if not 0 <= seed < seeds:
    raise ValueError(f"seed={seed}: the run in {out!r} has seeds 0..{seeds - 1}")
  st = jax.tree.map(lambda x: x[seed], state)
  # the parameters are an argument, not constants baked into the program: every seed and
  # checkpoint of a config shares one compiled `act`
  act = functools.partial(jax.jit(trainer.policy_step), st)
  return Policy(act=act, init=trainer.policy_init, env=env, trainer=trainer, state=st,
                seed=seed, checkpoint=step)
