"""hirl_jax.runtime: tune_malloc keeps freed large blocks in the process for reuse; cpu_times and
steal_share read the hypervisor's steal from /proc/stat."""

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


STAT = """cpu  2176469 7 149459 574936 1951 3 823 172437 11 13
cpu0 1088000 3 74000 287000 900 1 400 86000 5 6
intr 12345 0 0
"""


def test_cpu_times_reads_the_aggregate_cpu_line(tmp_path):
  path = tmp_path / "stat"
  path.write_text(STAT)
  # steal is the 8th field; total sums the first 8 (guest and guest_nice are inside user, nice)
  assert runtime.cpu_times(str(path)) == (172437, 2176469 + 7 + 149459 + 574936 + 1951 + 3
                                          + 823 + 172437)
  path.write_text("cpu  1 2 3 4 5 6 7\n")  # a kernel without the steal field
  assert runtime.cpu_times(str(path)) is None
  path.write_text("intr 1 2\n")
  assert runtime.cpu_times(str(path)) is None
  assert runtime.cpu_times(str(tmp_path / "absent")) is None
  live = runtime.cpu_times()  # this machine's own (the project runs on Linux)
  assert live is not None and 0 <= live[0] <= live[1]


def test_steal_share_between_two_readings():
  assert runtime.steal_share((100, 1000), (130, 1200)) == pytest.approx(0.15)
  assert runtime.steal_share((100, 1000), (100, 1200)) == 0.0
  assert runtime.steal_share((100, 1000), (300, 1200)) == 1.0
  assert runtime.steal_share((100, 1000), (400, 1200)) == 1.0  # kept in [0, 1]
  assert runtime.steal_share((100, 1000), (50, 1200)) == 0.0
  assert runtime.steal_share(None, (100, 1000)) is None
  assert runtime.steal_share((100, 1000), None) is None
  assert runtime.steal_share((100, 1000), (100, 1000)) is None  # no tick between them


X86 = """processor	: 0
vendor_id	: AuthenticAMD
cpu family	: 25
model		: 17
model name	: AMD EPYC
flags		: fpu sse2 avx avx2 fma avx512f avx512bw

processor	: 1
vendor_id	: AuthenticAMD
cpu family	: 25
model		: 17
model name	: another name the first block's wins over
flags		: fpu
"""
ARM = """processor	: 0
BogoMIPS	: 243.75
Features	: fp asimd evtstrm sve
CPU implementer	: 0x41
"""


def test_machine_info_reads_the_first_processor(tmp_path):
  path = tmp_path / "cpuinfo"
  path.write_text(X86)
  m = runtime.machine_info(str(path))
  assert (m["cpu"], m["cpu_family"], m["cpu_model"]) == ("AMD EPYC", "25", "17")
  assert m["isa"] == ["avx2", "avx512f"]  # in ISA_FLAGS' order; avx and avx512bw not listed
  assert m["cores"] == len(os.sched_getaffinity(0))
  import jax
  import jaxlib
  assert (m["jax"], m["jaxlib"]) == (jax.__version__, jaxlib.__version__)
  path.write_text(ARM)
  m = runtime.machine_info(str(path))
  assert m["isa"] == ["asimd", "sve"] and m["cpu_family"] is None and m["cpu_model"] is None
  m = runtime.machine_info(str(tmp_path / "absent"))
  assert m["isa"] == [] and m["cpu_family"] is None and m["cores"] >= 1
  json.dumps(m)  # machine.json holds it as it is
