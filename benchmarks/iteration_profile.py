"""Where a training iteration's time goes: exclusive time per part of the trainer, from a trace.

    python benchmarks/iteration_profile.py [--task antmaze] [--algo hiro] [--iters 8]
        [--set key=value ...] [--run RUN_DIR [--seed 0]] [--no-tune-malloc] [--top 0]

It compiles `iters` training iterations in one jitted scan (the program
benchmarks/train_throughput.py times: collection and every update the schedule owes, no
evaluation; from a fresh state, or with `--run` from a run folder's last checkpoint, its
trainer and one seed's state: a walking ant and a full buffer), calls it once, times a second
call and traces a third with jax.profiler (its trace-viewer file, `*.trace.json.gz`). Every
XLA:CPU thunk in the trace names its HLO instruction; the compiled module's metadata gives that
instruction's op_name, whose named scopes (set in hirl_jax/train.py; `SCOPES` below) name the
part: `physics`, `act`, `subgoal`, `reset`, `store`, and under `lo` / `hi` the updates'
`sample`, `critic`, `actor` (HIRO's `correction` inside the high level's sample; HiRL's
`student_critic` and `student_actor`). A part that is only `lo` or `hi` is those scans' own
control flow. A thunk's exclusive time is its duration less that of the thunks nested in it on
its thread (while loops and conditionals hold their bodies). Prints each part's ms per iteration
and share, then the thunks' sum against the traced call's wall time (the two cores may run
thunks at once, so the sum can exceed it) and the untraced call's time, the peer that shows the
tracer's own cost. That cost falls mostly on parts made of many small thunks (the physics'
solver loops: see the thunks/iter column), so read their ms as upper bounds and time them
alone (benchmarks/env_throughput.py). `--top N` also lists the N costliest HLO instructions.
Keep `iters` small: the trace keeps at most about a million events.
"""

from __future__ import annotations

import argparse
import collections
import glob
import gzip
import json
import os
import re
import tempfile
import time


import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

from hirl_jax.runtime import tune_malloc  # noqa: E402
from hirl_jax.train import vmap_seeds  # noqa: E402

# The trainer's named scopes (hirl_jax/train.py). tests/test_profile.py checks that each one
# is in the lowered program, so a renamed scope cannot silently fall into "other".
SCOPES = ("physics", "act", "subgoal", "reset", "store", "lo", "hi", "sample", "critic", "actor",
          "correction", "student_critic", "student_actor", "new_student", "merge", "evaluate")


def exclusive_times(events, counts: dict | None = None) -> dict:
  """{(hlo_module, hlo_op): exclusive microseconds} from trace events (dicts with ph, ts, dur,
  pid, tid, args.hlo_op, args.hlo_module). On each thread an event inside another one's span is
  its child; the parent's exclusive time is its duration less its direct children's. `counts`,
  if given, receives the number of events per key."""
  by_thread = collections.defaultdict(list)
  for e in events:
    a = e.get("args") or {}
    if e.get("ph") == "X" and "hlo_op" in a:
      by_thread[e.get("pid"), e.get("tid")].append(e)
  out = collections.Counter()
  for evs in by_thread.values():
    evs.sort(key=lambda e: (e["ts"], -e["dur"]))
    stack = []  # (end, key)
    for e in evs:
      start, end = e["ts"], e["ts"] + e["dur"]
      while stack and stack[-1][0] <= start:
        stack.pop()
      key = (e["args"]["hlo_module"], e["args"]["hlo_op"])
      out[key] += e["dur"]
      if counts is not None:
        counts[key] = counts.get(key, 0) + 1
      if stack and end <= stack[-1][0]:
        out[stack[-1][1]] -= e["dur"]
      stack.append((end, key))
  return dict(out)


def op_names(hlo_text: str) -> tuple[str, dict]:
  """(module name, {instruction: op_name}) from a compiled module's text. An instruction without
  metadata (XLA's own copies of a while loop's carry, say) takes the op_name of the nearest
  instruction up its chain of callers that has one (the while, call or fusion that runs its
  computation)."""
  module = re.search(r"HloModule ([\w.\-]+)", hlo_text).group(1)
  own, comp_of, caller_of, comp = {}, {}, {}, None
  for line in hlo_text.splitlines():
    head = re.match(r"(?:ENTRY )?%([\w.\-]+) \(.*\{\s*$", line)
    if head:
      comp = head.group(1)
      continue
    m = re.match(r"\s*(?:ROOT )?%([\w.\-]+) = ", line)
    if not m or comp is None:
      continue
    name = m.group(1)
    comp_of[name] = comp
    op = re.search(r'op_name="([^"]*)"', line)
    if op:
      own[name] = op.group(1)
    callees = re.findall(r"(?:calls|body|condition|to_apply|true_computation|false_computation)"
                         r"=%([\w.\-]+)", line)
    for group in re.findall(r"branch_computations=\{([^}]*)\}", line):
      callees += re.findall(r"%([\w.\-]+)", group)
    for c in callees:
      caller_of.setdefault(c, name)
  names = {}
  for name in comp_of:
    up, seen = name, set()
    while up not in own and up not in seen:
      seen.add(up)
      up = caller_of.get(comp_of.get(up), up)
    if up in own:
      names[name] = own[up]
  return module, names


def part_of(op_name: str | None) -> str:
  """The trainer's scopes in an op_name, outermost first ("hi/sample/correction"); "other"
  where there are none."""
  parts = [c for c in (op_name or "").split("/") if c in SCOPES]
  return "/".join(parts) or "other"


def parts(times: dict, module: str, names: dict) -> dict:
  """{part: summed values} of `times` ({(module, op): value}) for the thunks of `module`."""
  out = collections.Counter()
  for (mod, op), us in times.items():
    if mod == module:
      out[part_of(names.get(op))] += us
  return dict(out)


def read_trace(log_dir: str) -> list:
  """The trace events jax.profiler.stop_trace wrote under `log_dir` (trace-viewer JSON)."""
  path, = glob.glob(os.path.join(log_dir, "**", "*.trace.json.gz"), recursive=True)
  data = json.load(gzip.open(path))
  return data["traceEvents"] if isinstance(data, dict) else data


def main():
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--task", default="antmaze")
  p.add_argument("--algo", default="hiro")
  p.add_argument("--iters", type=int, default=8)
  p.add_argument("--set", action="append", default=[], help="TrainConfig field=json value")
  p.add_argument("--run", help="profile from this run folder's last checkpoint instead")
  p.add_argument("--seed", type=int, default=0, help="with --run: the seed's state")
  p.add_argument("--no-tune-malloc", action="store_true")
  p.add_argument("--top", type=int, default=0, help="also list the N costliest instructions")
  a = p.parse_args()
  if not a.no_tune_malloc:
    tune_malloc()  # as experiments/run.py does (hirl_jax/runtime.py)
  from benchmarks.common import timed
  from benchmarks.train_throughput import build
  if a.run:
    from hirl_jax import load_policy
    pol = load_policy(a.run, seed=a.seed)
    tr, st, step = pol.trainer, pol.state, pol.trainer.iteration  # one seed, unbatched
    first = int(st.steps) // tr.cfg.steps_per_iter
    what = f"checkpoint {pol.checkpoint} of {a.run}, seed {a.seed}"
  else:
    _, tr, hyper = build(a.task, a.algo, a.set)
    st = jax.jit(vmap_seeds(tr.init))(jax.random.split(jax.random.PRNGKey(0), 1), hyper)
    step, first = vmap_seeds(tr.iteration), 0
    what = f"{a.task} {a.algo} {' '.join(a.set)}, fresh state"
  its = first + jnp.arange(a.iters)
  f = jax.jit(lambda s: jax.lax.scan(step, s, its)[0], donate_argnums=0)
  f = f.lower(st).compile()
  module, names = op_names(f.as_text())
  wall, st = timed(f, st, reps=1, donated=True)
  with tempfile.TemporaryDirectory() as d:
    jax.profiler.start_trace(d)
    t = time.perf_counter()
    st = jax.block_until_ready(f(st))
    traced = time.perf_counter() - t
    jax.profiler.stop_trace()
    counts = {}
    times = exclusive_times(read_trace(d), counts)
  per, per_n = parts(times, module, names), parts(counts, module, names)
  total = sum(per.values())
  n, steps = a.iters, a.iters * tr.cfg.steps_per_iter
  print(f"{what}: {n} iterations of {tr.cfg.steps_per_iter} env "
        f"steps, {tr.n_lo_updates} low-level critic steps, {tr.n_hi_updates} high-level")
  print(f"{'part':28s} {'ms/iter':>8s} {'share':>6s} {'thunks/iter':>11s}")
  for k, us in sorted(per.items(), key=lambda kv: -kv[1]):
    print(f"{k:28s} {us / 1e3 / n:8.2f} {us / total:6.1%} {per_n[k] / n:11.0f}")
  print(f"thunks' sum {total / 1e3 / n:.2f} ms/iter; traced call {traced * 1e3 / n:.2f} ms/iter "
        f"({steps / traced:.1f} env steps/s); untraced {wall * 1e3 / n:.2f} ms/iter "
        f"({steps / wall:.1f} env steps/s; the tracer costs {traced / wall:.2f}x)")
  if a.top:
    ours = sorted(((us, op) for (mod, op), us in times.items() if mod == module), reverse=True)
    for us, op in ours[:a.top]:
      print(f"  {us / 1e3 / n:7.2f} ms/iter  {op:32s} {names.get(op, '')}")


if __name__ == "__main__":
  main()
