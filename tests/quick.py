"""`jit` for the tests' mechanics programs: programs that run for seconds but take a minute or
more to compile, such as a whole training loop run for a few iterations.

They are compiled with `hirl_jax.train.QUICK_COMPILE`, XLA's CPU backend optimisation off: on
this 2-core CPU test_hirl.py and test_update_counts.py took 243 s instead of 368 s, while
running about 2x slower (docs/ci-profile.md). The maths is the same float32 maths, but
not always bit for bit the program a default `jax.jit` makes, so a test that compares two
programs bitwise compiles both here. Tests whose cost is running keep `jax.jit`: the learning
tests, and the MJX ant rollouts of test_faithful.py and test_envs.py, which each run several
times and at -O0 ran 1.7-3x slower (docs/ci-profile.md).
"""

import functools

import jax

from envs import reference
from hirl_jax.train import QUICK_COMPILE

jit = functools.partial(jax.jit, compiler_options=QUICK_COMPILE)

# envs.reference's random starts and actions (test_physics_parts.py)
random_inputs = functools.partial(reference.random_inputs, compiler_options=QUICK_COMPILE)

# The same options as XLA_FLAGS, for programs the tests cannot pass compiler_options to (brax's
# trainers jit their own functions): set in a subprocess's environment, they apply to every
# program it compiles.
XLA_FLAGS = " ".join(f"--{k}={str(v).lower()}" for k, v in QUICK_COMPILE.items())
