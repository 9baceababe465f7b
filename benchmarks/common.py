"""What the benchmarks share: timing a jitted call, the machine's matmul peaks, a random-action
rollout of an env, and alternating A/B rounds of `train_throughput.py --case` in fresh
processes (so that the machine's drift falls on every case alike)."""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

import jax
import jax.numpy as jnp

def mlp_flops(sizes):
  return sum(2 * a * b for a, b in zip(sizes[:-1], sizes[1:]))

def timed(fn, *args, reps=3, donated=False, times=None):
  """Best wall time of `reps` calls; each call's time is appended to `times` if given. With
  `donated`, fn takes and returns the one state, which is threaded through the calls (as the
  runner does), so only one copy is ever alive."""
  times = [] if times is None else times
  out = jax.block_until_ready(fn(*args))
  for _ in range(reps):
    if donated:
      args = (out,) + args[1:]
    t = time.perf_counter()
    out = jax.block_until_ready(fn(*args))
    times.append(time.perf_counter() - t)
  return min(times[-reps:]), out

def matmul_peaks():
  x = jnp.ones((1024, 1024), jnp.float32)
  t, _ = timed(jax.jit(lambda a: a @ a), x, reps=10)
  big = 2 * 1024 ** 3 / t
  h, w = jnp.ones((100, 300)), jnp.ones((300, 300)) * 1e-3
  chain = jax.jit(lambda h, w: jax.lax.fori_loop(0, 200, lambda i, h: jnp.maximum(h @ w, 0), h))
  t, _ = timed(chain, h, w, reps=5)
  small = 200 * 2 * 100 * 300 * 300 / t
  return big, small

def compile_rollout(env, batch: int, steps: int):
  """(compiled fn(key) -> obs, compile seconds): `steps` random-action steps of `batch` envs."""
  def rollout(key):
    k_reset, k_act = jax.random.split(key)
    state = jax.vmap(env.reset)(jax.random.split(k_reset, batch))
    def body(s, k):
      a = jax.random.uniform(k, (batch, env.action_size), minval=env.action_low,
                             maxval=env.action_high)
      return jax.vmap(env.step)(s, a), None
    state, _ = jax.lax.scan(body, state, jax.random.split(k_act, steps))
    return state.obs
  t0 = time.perf_counter()
  fn = jax.jit(rollout).lower(jax.random.PRNGKey(0)).compile()
  compile_s = time.perf_counter() - t0
  jax.block_until_ready(fn(jax.random.PRNGKey(1)))  # warm
  return fn, compile_s

REPEATS = 3  # readings per rate; the best is reported (one reading moved by ~20 % run to run)

def timed_rate(fn, batch: int, steps: int, key: jax.Array) -> float:
  """Env steps/s of a `compile_rollout` function: the best of REPEATS calls."""
  best = 0.0
  for r in range(REPEATS):
    t0 = time.perf_counter()
    jax.block_until_ready(fn(jax.random.fold_in(key, r)))
    best = max(best, batch * steps / (time.perf_counter() - t0))
  return best

def one_case(task, algo, flag, sets, iters, args=(), tunables="", prefix=()) -> dict:
  """`train_throughput.py --case` in a fresh process, with XLA flag `flag`, TrainConfig `--set`
  values `sets`, extra command-line `args` and GLIBC_TUNABLES `tunables` (none if empty), the
  process started through the command `prefix` if given (e.g. `setarch x86_64 -R`): its result
  dict (sps_per_seed, flops, ...)."""
  case = json.dumps({"task": task, "algo": algo, "seeds": 1})
  cmd = [*prefix, sys.executable, os.path.join(os.path.dirname(__file__), "train_throughput.py"),
         "--case", case, "--iters", str(iters), *args] + sum((["--set", s] for s in sets), [])
  env = dict(os.environ, XLA_FLAGS=" ".join(f for f in (os.environ.get("XLA_FLAGS", ""), flag) if f))
  if tunables:
    env["GLIBC_TUNABLES"] = ":".join(t for t in (os.environ.get("GLIBC_TUNABLES", ""), tunables) if t)
  out = subprocess.run(cmd, capture_output=True, text=True, env=env)
  if out.returncode:
    raise RuntimeError(f"case {flag!r} {list(args)} GLIBC_TUNABLES={tunables!r} "
                       f"prefix={list(prefix)} failed:\n{out.stderr[-2000:]}")
  return json.loads(out.stdout.strip().splitlines()[-1])

def alternating_rounds(cases: dict, rounds: int, task: str, algo: str, iters: int,
                       title: str, width: int = 72) -> dict:
  """cases: name -> (XLA flag, TrainConfig `--set` values[, extra train_throughput args[,
  GLIBC_TUNABLES]]), the first being the baseline. Runs `rounds` rounds, each case once per
  round in a fresh process; prints every round's env steps/s, then per case the median and the median per-round ratio to
  the baseline. Returns name -> the rounds' result dicts (`one_case`)."""
  runs = {c: [] for c in cases}
  for r in range(rounds):
    for c, (flag, sets, *args) in cases.items():
      runs[c].append(one_case(task, algo, flag, sets, iters, *args))
      print(f"round {r + 1} {c:{width}s} {runs[c][-1]['sps_per_seed']:7.1f} env steps/s",
            flush=True)
  sps = {c: [x["sps_per_seed"] for x in runs[c]] for c in cases}
  base = sps[next(iter(cases))]
  print(f"\n{title}, median of {rounds} alternating rounds")
  print(f"{'case':{width}s} {'env steps/s':>11s} {'x baseline':>10s}")
  for c in cases:
    ratio = statistics.median(x / b for x, b in zip(sps[c], base))
    print(f"{c:{width}s} {statistics.median(sps[c]):11.1f} {ratio:10.2f}")
  return runs

def round_args(p: argparse.ArgumentParser, rounds: int = 3) -> None:
  """The options every alternating-rounds script takes: --rounds, --task, --algo, --iters and
  --set (TrainConfig field=json value, all cases)."""
  p.add_argument("--rounds", type=int, default=rounds)
  p.add_argument("--task", default="antmaze")
  p.add_argument("--algo", default="hiro")
  p.add_argument("--iters", type=int, default=20)
  p.add_argument("--set", action="append", default=[], help="TrainConfig field=json value, all cases")
