"""One MJX env object per task for the test files that conftest.py runs in one pytest worker
(its GROUPS). Compiled programs are cached per env object (`envs.reference.rollout_mjx`, the
jitted functions of test_envs.py's `Sim`), so files that take their envs from here compile each
shared program once: an ant program costs about a minute of CI."""

import functools

import envs


@functools.lru_cache(maxsize=None)
def env(name: str) -> envs.MazeEnv:
  return envs.make(name)
