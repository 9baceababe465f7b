"""Process settings that make XLA's CPU programs run faster without touching their maths.

`tune_malloc()` keeps glibc's malloc from giving large freed blocks back to the kernel. XLA:CPU's
library fusions (YNNPACK) allocate their intermediates with malloc on every call; glibc serves a
block above its mmap threshold with freshly mapped pages and unmaps it when it is freed, so each
call page-faults its intermediates in again (HIRO's correction on Ant Maze: 10,000 x 300 floats,
12 MB, per layer). With a fixed threshold above those blocks and a high trim threshold the freed
blocks stay in the heap and the next call reuses them: `python benchmarks/malloc_tuning.py`
measures the trainer with and without it in alternating fresh processes.

Call it once, first thing in a process, before JAX allocates (experiments/run.py and the
benchmarks do); elsewhere than glibc it does nothing.

`cpu_times()` and `steal_share()` read how much of the machine's CPU time its hypervisor gave to
other guests (Linux's "steal" in /proc/stat): on a shared VM that time is lost to every process,
so a wall-clock figure taken while it was high is slower than the machine. experiments/run.py
writes the share for each block in metrics.csv's `steal` column.

`machine_info()` describes the machine a process runs on (CPU model, its vector extensions, the
cores the process may use, jax's versions): experiments/run.py keeps one entry per start of a
run in its machine.json, since minutes to success compare only between like machines.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import importlib.metadata
import os
import platform

PROC_STAT = "/proc/stat"
CPUINFO = "/proc/cpuinfo"
ISA_FLAGS = ("avx2", "avx512f", "amx_tile", "asimd", "sve")  # the matmul paths XLA:CPU picks from

# glibc's mallopt parameters (malloc.h)
M_TRIM_THRESHOLD, M_TOP_PAD, M_MMAP_THRESHOLD = -1, -2, -3

MMAP_THRESHOLD = 32 << 20  # the largest every glibc accepts (older ones cap it at 32 MiB)
TRIM_THRESHOLD = 1 << 30  # free memory kept at the heap's top before it is returned
TOP_PAD = 64 << 20  # the heap grows by at least this, so fewer growths fault fewer pages


def tune_malloc(mmap_threshold: int = MMAP_THRESHOLD, trim_threshold: int = TRIM_THRESHOLD,
                top_pad: int = TOP_PAD) -> bool:
  """Sets glibc malloc's mmap threshold, trim threshold and top pad (bytes) for this process.
  Returns True if glibc accepted all three, False where this is not glibc. Setting the mmap
  threshold also turns off glibc's own adjustment of it. Raises ValueError, naming the
  setting, on a value outside 0 to 2**31 - 1 or one glibc refuses."""
  if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
    return False
  libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
  for name, param, value in (("mmap_threshold", M_MMAP_THRESHOLD, mmap_threshold),
                             ("trim_threshold", M_TRIM_THRESHOLD, trim_threshold),
                             ("top_pad", M_TOP_PAD, top_pad)):
    if not 0 <= value < 2 ** 31 or libc.mallopt(param, value) != 1:
      raise ValueError(f"tune_malloc: {name}={value!r} refused; allowed: 0 to 2**31 - 1 bytes "
                       f"that this glibc's mallopt accepts ({MMAP_THRESHOLD} for mmap_threshold "
                       f"is accepted by every glibc)")
  return True


def cpu_times(path: str = PROC_STAT) -> tuple[int, int] | None:
  """(steal, total) CPU time in clock ticks over all the machine's CPUs since boot, from the
  aggregate `cpu` line of /proc/stat (total: user + nice + system + idle + iowait + irq +
  softirq + steal; guest time is already inside user and nice). None where there is no such
  file or line (not Linux), or it has no steal field (kernels before 2.6.11)."""
  try:
    with open(path) as f:
      for line in f:
        fields = line.split()
        if fields and fields[0] == "cpu":
          if len(fields) < 9:
            return None
          ticks = [int(v) for v in fields[1:9]]
          return ticks[7], sum(ticks)
  except (OSError, ValueError):
    return None
  return None


def steal_share(before: tuple[int, int] | None, after: tuple[int, int] | None) -> float | None:
  """The share of the machine's CPU time stolen between two `cpu_times()` readings, in [0, 1];
  None if either reading is None or no tick passed between them."""
  if before is None or after is None or after[1] <= before[1]:
    return None
  return min(max((after[0] - before[0]) / (after[1] - before[1]), 0.0), 1.0)


def machine_info(cpuinfo: str = CPUINFO) -> dict:
  """What this process runs on: `cpu` (the model name), `cpu_family` and `cpu_model` (x86's
  numbers, which tell CPUs of one name apart), `isa` (which of ISA_FLAGS the CPU reports),
  `cores` (those this process may run on), `machine` (the architecture) and the `jax` and
  `jaxlib` versions. Fields that /proc/cpuinfo lacks are None (`isa` empty): not Linux, or an
  architecture that names them otherwise."""
  fields = {}
  try:
    with open(cpuinfo) as f:
      for line in f:
        if not line.strip():
          break  # the first processor's block describes them all
        k, _, v = line.partition(":")
        fields.setdefault(k.strip(), v.strip())
  except OSError:
    pass

  def version(pkg):
    try:
      return importlib.metadata.version(pkg)
    except importlib.metadata.PackageNotFoundError:
      return None

  flags = set(fields.get("flags", fields.get("Features", "")).split())
  try:
    cores = len(os.sched_getaffinity(0))
  except (AttributeError, OSError):  # no affinity mask outside Linux
    cores = os.cpu_count()
  return {"cpu": fields.get("model name") or platform.processor() or None,
          "cpu_family": fields.get("cpu family"), "cpu_model": fields.get("model"),
          "isa": [f for f in ISA_FLAGS if f in flags], "cores": cores,
          "machine": platform.machine() or None, "jax": version("jax"), "jaxlib": version("jaxlib")}
