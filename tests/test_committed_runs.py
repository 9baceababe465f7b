"""Every run committed under docs/results still reads and builds: its config.yaml, however old,
is migrated to today's keys (run_folder.as_current) and builds its env, trainer and Hyper
(run_folder.build_from_config), the state's shapes included, without compiling anything."""

import glob
import json
import os

import jax
import pytest

from hirl_jax import run_folder

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# keys that change neither the env nor the trainer's programs
NOT_BUILT = ("out", "seed", "only_seed", "workers", "resume", "keep_checkpoints", "keep_every",
             "checkpoint_every", "compile", "logger", "tune_malloc")


def committed_configs() -> dict:
  """{one folder per distinct buildable config: its config} of the runs under docs/results."""
  found = {}
  for path in sorted(glob.glob(os.path.join(ROOT, "docs", "results", "**", "config.yaml"),
                               recursive=True)):
    folder = os.path.dirname(path)
    c = run_folder.read_config(folder)
    key = json.dumps({k: v for k, v in c.items() if k not in NOT_BUILT}, sort_keys=True)
    found.setdefault(key, (os.path.relpath(folder, ROOT), c))
  return dict(found.values())


CONFIGS = committed_configs()


def test_there_are_committed_runs_of_every_kind():
  assert len(CONFIGS) >= 20
  assert {c["env"] for c in CONFIGS.values()} >= {"antmaze", "antpush", "antfall", "pointmaze"}
  assert {c.get("env_defaults", 1) for c in CONFIGS.values()} >= {1, 3}


@pytest.mark.parametrize("folder", sorted(CONFIGS))
def test_a_committed_run_builds(folder):
  c = CONFIGS[folder]
  if str(c["algo"]).startswith("brax_"):
    pytest.fail(f"{folder}: a brax run; this test builds trainers only")
  env, trainer, hyper, blocks = run_folder.build_from_config(c)
  assert blocks * c["eval_every"] >= c["steps"]
  # a pooled folder (experiments/pool.py) has seeds from several root seeds and no `seed`
  keys = run_folder.run_keys({"seed": 0, **c}) if "pooled_from" not in c else (
      jax.random.split(jax.random.PRNGKey(0), c["seeds"]))
  state = jax.eval_shape(jax.vmap(trainer.init, in_axes=(0, None)), keys, hyper)
  assert jax.tree.leaves(state)[0].shape[0] == (c["seeds"] if c.get("only_seed") is None else 1)
