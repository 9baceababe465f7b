"""Prints how closely each MJX task follows the MuJoCo C reference (what tests/test_faithful.py
asserts): KS p-values of displacement, path length and final height over 64 random-action
rollouts of 100 steps, the ratio of mean path lengths and the mean torso heights.

    python benchmarks/faithfulness.py [antmaze,antpush,antfall] [rollouts=64] [seed=1] [override=value ...]

`rollouts` and `seed` set the sample (the tests use 64 and seed 1; more rollouts make the KS
tests sharper); every other `key=value` is an `envs.make` override.
e.g. `python benchmarks/faithfulness.py antpush timestep=0.02 solref_timeconst=0.02` shows what
the 0.02 s step does to Push.
"""

import ast
import sys

import jax

from envs.reference import agreement, compare, summary_stats


def main(argv):
  names = (argv[0] if argv and "=" not in argv[0] else "antmaze,antpush,antfall").split(",")
  overrides = {k: ast.literal_eval(v) for k, v in (a.split("=", 1) for a in argv if "=" in a)}
  n, seed = overrides.pop("rollouts", 64), overrides.pop("seed", 1)
  print(f"{'task':<9} {'disp p':>7} {'path p':>7} {'height p':>8} {'path mjx/C':>10} "
        f"{'mean z mjx':>10} {'mean z C':>9}")
  for name in names:
    mjx_pos, c_pos = compare(name, jax.random.PRNGKey(seed), n=n, **overrides)
    a = agreement(mjx_pos, c_pos)
    path = summary_stats(mjx_pos)["path length"].mean() / summary_stats(c_pos)["path length"].mean()
    print(f"{name:<9} {a['displacement']:>7.3f} {a['path length']:>7.3f} "
          f"{a['final height']:>8.3f} {path:>10.3f} {a['mean height'][0]:>10.3f} "
          f"{a['mean height'][1]:>9.3f}", flush=True)


if __name__ == "__main__":
  main(sys.argv[1:])
