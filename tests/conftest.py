"""Shared test setup: the persistent compilation cache keeps reruns of the suite fast. It is the
one experiments/run.py uses ($JAX_COMPILATION_CACHE_DIR, else the repository's .jax_cache)."""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                "experiments"))
import run  # noqa: E402

run.use_compilation_cache()
