"""Fixed-seed tiny runs of every algorithm name, recorded to tests/data/golden_runs.json.

Each name trains the point maze's test double at seed 0 for 4 blocks of 200 env steps (with
HiRL's two student phases and both merges inside them), one jitted block at a time, and records
every block's metrics and a digest of the networks after the first block and after the last.
tests/test_golden.py reruns them and compares: a change to the trainer that moves a random-key
split, reorders an update or changes a loss changes these numbers. After the first block (one
iteration of updates, too few for rounding to grow) the comparison holds on any CPU to a tight
tolerance; the whole run is compared exactly where the CPU and JAX are those that recorded it
(rounding differs across CPUs and grows over 800 steps). `python tests/golden.py` rewrites the
file; do that only for a change that is meant to change the numbers, and say so in its commit.
"""

import json
import os

import jax
import numpy as np

import quick  # noqa: E402
from doubles import FreePointMaze  # noqa: E402
from hirl_jax import algos, runtime  # noqa: E402
from hirl_jax.train import make_train  # noqa: E402

CONFIG = algos.train_config

ALGOS = ("td3", "hac", "hiro", "hiro_norelabel", "hirl", "hirl_norelabel", "hirl_noex")
PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "golden_runs.json")
S = 2 * 10 * 2  # env steps per iteration: 2 segments x c x 2 envs
BLOCKS = 4  # of 5 iterations


def trainer(algo: str):
  env = FreePointMaze(episode_length=100)
  cfg = CONFIG(algo, total_steps=BLOCKS * 5 * S, eval_every=5 * S, warmup_steps=4 * S,
               eval_episodes=2, batch_size=32, buffer_size=2_000, hidden_lo=(32, 32),
               hidden_hi=(32, 32), num_envs=2, update_ratio=0.5, t_init=8 * S, t_student=5 * S,
               recent_window=50)
  return make_train(env, cfg)


def network_digest(state) -> dict:
  """Sum and sum of squares of every network's parameters, per level."""
  out = {}
  for name in ("lo", "hi", "student"):
    ts = getattr(state, name)
    if ts is None:
      continue
    for part in ("actor", "critic"):
      leaves = [np.asarray(x, np.float64) for x in jax.tree.leaves(getattr(ts, part))]
      out[f"{name}.{part}"] = [float(sum(x.sum() for x in leaves)),
                               float(sum((x * x).sum() for x in leaves))]
  return out


def run(algo: str) -> dict:
  """{"metrics": name -> per-block values, "first": networks after block 1, "last": after all}."""
  tr = trainer(algo)
  block = quick.jit(tr.block)
  st = quick.jit(tr.init)(jax.random.PRNGKey(0))
  metrics, first = [], None
  for b in range(BLOCKS):
    st, m = block(st, b)
    metrics.append(jax.device_get(m))
    first = first or network_digest(st)
  return {"metrics": {k: [np.asarray(m[k], np.float64).tolist() for m in metrics]
                      for k in sorted(metrics[0])},
          "first": first, "last": network_digest(st)}


def machine() -> dict:
  """What the floats depend on: hirl_jax.runtime.machine_info() (CPU model and family, its
  instruction sets, JAX and jaxlib) without the core count, which taskset changes."""
  info = runtime.machine_info()
  info.pop("cores")
  return info


if __name__ == "__main__":
  record = {"machine": machine(), "runs": {a: run(a) for a in ALGOS}}
  os.makedirs(os.path.dirname(PATH), exist_ok=True)
  with open(PATH, "w") as f:
    json.dump(record, f, indent=1)
  print(f"wrote {PATH}: {list(record['runs'])} on {record['machine']}")
