"""Shared test setup.

- The persistent compilation cache keeps reruns of the suite fast. It is the one
  experiments/run.py uses ($JAX_COMPILATION_CACHE_DIR, else the repository's .jax_cache).
- `make test` runs pytest-xdist with `--dist loadfile`: each test file is one unit of work, so
  its module-scoped fixtures and compiled programs are made once, in one worker. Here that
  scheduler also keeps the files of each of GROUPS together, in one worker, so that they share
  compiled programs across files (tests/shared_envs.py). (xdist's own `--dist loadgroup` marks
  do not group with the pinned pytest 9.2, whose nodes no longer take xdist's group suffix.)
- Units go to the workers heaviest first (BY_COST), so that no long file starts last while the
  other worker idles; xdist's own order is by the number of tests in a unit.
"""

import os

from experiments import run  # noqa: E402

run.use_compilation_cache()

GROUPS = {"tests/test_envs.py": "mjx-ants", "tests/test_faithful.py": "mjx-ants"}

# Test files by their seconds in a two-worker fresh-clone run, heaviest first (docs/ci-profile.md,
# with brax's SAC on Ant Maze taken out; test_envs.py and test_faithful.py count as
# one unit, their group); a file not listed goes first, as its cost is unknown.
BY_COST = ["test_envs.py", "test_faithful.py", "test_run.py", "test_point_layouts.py",
           "test_brax_train.py", "test_train.py", "test_hac.py", "test_golden.py", "test_faults.py",
           "test_hirl.py",
           "test_schedules.py", "test_physics_parts.py", "test_update_counts.py", "test_brax.py",
           "test_td3_buffer.py", "test_hiro.py", "test_readme.py", "test_pool.py",
           "test_runtime.py", "test_merge_dips.py", "test_profile.py", "test_train_throughput.py",
           "test_algos.py", "test_doubles.py"]


def pytest_collection_modifyitems(items):
  rank = {name: i for i, name in enumerate(BY_COST)}
  items.sort(key=lambda item: rank.get(os.path.basename(str(item.path)), -1))


def pytest_xdist_make_scheduler(config, log):
  if config.getvalue("dist") != "loadfile":
    return None  # xdist's own
  from xdist.scheduler import LoadFileScheduling
  config.option.loadscopereorder = False  # keep the collection's order: BY_COST

  class FileGroups(LoadFileScheduling):
    def _split_scope(self, nodeid: str) -> str:
      file = super()._split_scope(nodeid)
      return GROUPS.get(file, file)

  return FileGroups(config, log)
