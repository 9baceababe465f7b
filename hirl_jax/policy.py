"""A trained policy read back from a run folder (hirl_jax/run_folder.py reads the folder).

    policy = hirl_jax.load_policy("runs/pointmaze-hiro", seed=0)
    carry = policy.init()
    action, carry = policy.act(carry, obs, goal)  # pure and jitted; one env, unbatched

For a hierarchy, `act` picks a subgoal with the high level every c steps and returns the low
level's action; `carry` holds the subgoal between calls (start each episode from `init()`).
A brax run's folder (algo=brax_sac, brax_ppo) loads the same way, through brax's own
checkpoint loader: `act` is brax's deterministic policy on the task's obs and goal, with its
[-1, 1] action scaled to the control range as `envs.to_brax` does. A `workers=N` run's folder
loads seed i from its own run folder, out/seed-i/ (which `load_policy` and
`run_folder.load_state` also read directly, as the 1-seed run it is).
"""

from __future__ import annotations

import dataclasses
import functools
import os
from typing import Any, Callable

import jax
import jax.numpy as jnp

from hirl_jax.run_folder import (brax_checkpoints, brax_seed_checkpoints, env_overrides_of,
                                 load_state, read_config, seed_dir)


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
  config = read_config(out)
  if str(config["algo"]).startswith("brax_"):
    return _load_brax_policy(out, config, seed, step)
  if config.get("workers", 1) > 1:  # a workers=N run: seed i is its own run in out/seed-i
    _check_seed(out, seed, config["seeds"])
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


def _load_brax_policy(out: str, config: dict, seed: int, step: int | None) -> Policy:
  import envs
  from hirl_jax.train import PolicyCarry
  _check_seed(out, seed, config["seeds"])
  folder = brax_seed_checkpoints(out, seed)
  steps = brax_checkpoints(folder, config["algo"])
  if not steps or (step is not None and step not in steps):
    raise ValueError(f"{folder!r} holds no complete brax checkpoint"
                     + (f" at step {step} (it has {steps})" if steps and step is not None else ""))
  step = steps[-1] if step is None else step
  from unittest import mock

  from brax.training import checkpoint, networks
  if config["algo"] == "brax_sac":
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
    network_config = agent_checkpoint.load_config(path)
  params = agent_checkpoint.load(path)
  nets = checkpoint.get_network(network_config, factory)
  inference = agent_networks.make_inference_fn(nets)(params, deterministic=True)
  env = envs.make(config["env"], **env_overrides_of(config))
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
