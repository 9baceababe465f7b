"""hirl_jax.runtime.tune_malloc: freed large blocks stay in the process for reuse."""

import json
import os
import subprocess
import sys

import pytest

from hirl_jax import runtime

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# In a fresh process: three 30 MB blocks written and freed, five rounds; prints the minor page
# faults of rounds 2-5 per round. With glibc's defaults the first free raises the mmap threshold
# to 30 MB and the trim threshold to 60 MB, so each round's 90 MB at the heap's top is returned
# to the kernel and the next round faults it in again; with tune_malloc it is kept.
ROUNDS = """
import ctypes, json, resource, sys
sys.path.insert(0, {root!r})
from hirl_jax import runtime
applied = runtime.tune_malloc() if {tuned} else None
libc = ctypes.CDLL("libc.so.6")
libc.malloc.restype = ctypes.c_void_p
libc.free.argtypes = [ctypes.c_void_p]
size, faults = 30 << 20, []
for r in range(5):
  before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
  blocks = [libc.malloc(size) for _ in range(3)]
  for b in blocks:
    ctypes.memset(b, 1, size)
  for b in blocks:
    libc.free(b)
  faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
print(json.dumps({{"applied": applied, "faults": faults[1:]}}))
"""


def _rounds(tuned: bool) -> dict:
  out = subprocess.run([sys.executable, "-c", ROUNDS.format(root=ROOT, tuned=tuned)],
                       capture_output=True, text=True, check=True)
  return json.loads(out.stdout)


def test_tune_malloc_keeps_freed_blocks_for_reuse():
  pages = 3 * (30 << 20) // os.sysconf("SC_PAGE_SIZE")
  default, tuned = _rounds(False), _rounds(True)
  assert tuned["applied"] is True
  # the scenario is real under glibc's defaults: every round faults its blocks in again
  assert min(default["faults"]) > 0.9 * pages, default
  # tuned, later rounds reuse the heap's pages: under 1 % of them fault
  assert max(tuned["faults"]) < 0.01 * pages, tuned


def test_tune_malloc_names_a_refused_value():
  with pytest.raises(ValueError, match=r"trim_threshold=-1 refused; allowed: 0 to 2\*\*31 - 1"):
    runtime.tune_malloc(trim_threshold=-1)
