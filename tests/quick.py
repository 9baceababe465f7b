"""`jit` for the tests' mechanics programs: programs that run for seconds but take a minute or
more to compile, such as a whole training loop run for a few iterations, or an ant rollout.

They are compiled with `hirl_jax.train.QUICK_COMPILE`, XLA's CPU backend optimisation off: on
this 2-core CPU test_hirl.py and test_update_counts.py took 243 s instead of 368 s, while
running about 2x slower (docs/ci-profile.md, session 8). The maths is the same float32 maths, but
not always bit for bit the program a default `jax.jit` makes, so a test that compares two
programs bitwise compiles both here. Tests whose cost is running (the learning tests) keep
`jax.jit`.
"""

import functools

import jax

from envs import reference
from hirl_jax.train import QUICK_COMPILE

jit = functools.partial(jax.jit, compiler_options=QUICK_COMPILE)

# envs.reference's checking programs (test_faithful.py, test_envs.py, test_physics_parts.py)
random_inputs = functools.partial(reference.random_inputs, compiler_options=QUICK_COMPILE)
rollout_mjx = functools.partial(reference.rollout_mjx, compiler_options=QUICK_COMPILE)
