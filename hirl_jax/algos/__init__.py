"""The algorithms, one family per file, and the registry of their names.

    from hirl_jax import algos
    algos.get_algo("hiro_norelabel")         # Hiro(name="hiro_norelabel", relabel=False)
    cfg = algos.train_config("hirl", num_envs=4, t_init=100_000)  # a TrainConfig
    algos.register("hiro_fixed", MyHiro())   # a variant: its own file and this line

An algorithm is a frozen dataclass of its static fields plus the hooks the trainer calls
(algos/base.py). The ablations are constructor arguments of their algorithm.
"""

from __future__ import annotations

import dataclasses

from hirl_jax.algos.base import Algorithm
from hirl_jax.algos.hac import Hac
from hirl_jax.algos.hiro import Hiro
from hirl_jax.algos.hirl import HiRL
from hirl_jax.algos.td3 import TD3
from hirl_jax.algos.two_level import TwoLevel

REGISTRY: dict[str, Algorithm] = {}


def register(name: str, algo: Algorithm) -> Algorithm:
  """Makes `algo` available as `name` (TrainConfig(algo=name), experiments/run.py algo=name)."""
  if not isinstance(algo, Algorithm):
    raise TypeError(f"register({name!r}, ...): {type(algo).__name__} is not an Algorithm")
  REGISTRY[name] = dataclasses.replace(algo, name=name)
  return REGISTRY[name]


for _name, _algo in (("td3", TD3()), ("hac", Hac()), ("hiro", Hiro()),
                     ("hiro_norelabel", Hiro(relabel=False)), ("hirl", HiRL()),
                     ("hirl_norelabel", HiRL(relabel=False)),
                     ("hirl_noex", HiRL(multi_policy=False))):
  register(_name, _algo)


def names() -> tuple[str, ...]:
  return tuple(REGISTRY)


def get_algo(name: str) -> Algorithm:
  if name not in REGISTRY:
    raise ValueError(f"algo={name!r}: allowed: {list(REGISTRY)}")
  return REGISTRY[name]


def own_fields(algo: Algorithm) -> set[str]:
  """The static fields an algorithm declares (its config), without its name."""
  return {f.name for f in dataclasses.fields(algo)} - {"name"}


def shared_fields() -> set[str]:
  """TrainConfig's fields, which every algorithm takes, without `algo`."""
  from hirl_jax.train import TrainConfig
  return {f.name for f in dataclasses.fields(TrainConfig)} - {"algo"}


def setting_default(name: str, key: str):
  """The default of setting `key` for algorithm `name`: its own field's, else TrainConfig's, else
  that of the registered algorithm that has it (KeyError if none has it)."""
  from hirl_jax.train import TrainConfig
  for source in (get_algo(name), TrainConfig(), *REGISTRY.values()):
    if key != "name" and key in {f.name for f in dataclasses.fields(source)}:
      return getattr(source, key)
  raise KeyError(key)


def setting_names(name: str) -> list[str]:
  """The settings algorithm `name` takes: its own fields (but those its name fixes) and
  TrainConfig's."""
  algo = get_algo(name)
  return sorted((own_fields(algo) - set(algo.variant_fields)) | shared_fields())


def train_config(name: str, **fields):
  """The TrainConfig of algorithm `name` with `fields`: each goes to the algorithm where it is one
  of its fields, else to TrainConfig. A field of another registered algorithm only (a run
  config lists every algorithm's) is left out; any other name is an error. A field that tells
  registered variants apart (relabel: hiro or hiro_norelabel) is fixed by the name."""
  from hirl_jax.train import TrainConfig
  algo = get_algo(name)
  shared = shared_fields()
  mine, others = own_fields(algo), set().union(*(own_fields(a) for a in REGISTRY.values()))
  unknown = sorted(set(fields) - mine - shared - others)
  if unknown:
    raise ValueError(f"{unknown[0]}={fields[unknown[0]]!r}: not a setting of algo={name!r}; "
                     f"allowed: {setting_names(name)}")
  for k in set(algo.variant_fields) & set(fields):
    if fields[k] != getattr(algo, k):
      others = [n for n, a in REGISTRY.items()
                if type(a) is type(algo) and getattr(a, k) == fields[k]]
      instead = f", or algo={others[0]!r}" if others else ""
      raise ValueError(f"{k}={fields[k]!r}: algo={name!r} has {k}={getattr(algo, k)!r}, set by "
                       f"its name; allowed: {getattr(algo, k)!r}{instead}")
  algo = dataclasses.replace(algo, **{k: v for k, v in fields.items() if k in mine})
  train = {**algo.config_defaults, **{k: v for k, v in fields.items() if k in shared}}
  return TrainConfig(algo=algo, **train)


__all__ = ["Algorithm", "TD3", "TwoLevel", "Hiro", "Hac", "HiRL", "REGISTRY", "register",
           "names", "get_algo", "setting_default", "setting_names",
           "train_config"]
