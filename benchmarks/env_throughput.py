"""Env steps/s of the MJX tasks against MuJoCo C stepping the same `mj_model`, and compile times.

    python benchmarks/env_throughput.py [--tasks antmaze,antpush] [--batches 1,16,128] [--steps 200]

One env step is one control step (`frame_skip` physics steps). MuJoCo C runs the identical model
(same XML, same integrator and solver settings) on one core, then one process per core.
"brax" steps the same env through `envs.brax_wrap(envs.to_brax(env))`, what brax's trainers
step (the adapter, brax's EpisodeWrapper and the fresh auto-reset); brax/mjx is its ratio to
stepping the env directly (the target: >= 0.95).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import time

import jax
import mujoco
import numpy as np

import envs
from envs.maze import build_xml
from hirl_jax.runtime import tune_malloc
from benchmarks.common import compile_rollout, timed_rate


def mjx_rate(env, batch: int, steps: int) -> tuple[float, float]:
  """(env steps/s, compile seconds) of `steps` random-action steps of `batch` envs in lax.scan."""
  fn, compile_s = compile_rollout(env, batch, steps)
  return timed_rate(fn, batch, steps, jax.random.PRNGKey(2)), compile_s


def brax_rate(env, batch: int, steps: int) -> float:
  """Env steps/s through brax's interface (see the module docstring), timed like mjx_rate."""
  wrapped = envs.brax_wrap(envs.to_brax(env), episode_length=env.config.episode_length)

  def rollout(key):
    k_reset, k_act = jax.random.split(key)
    state = wrapped.reset(jax.random.split(k_reset, batch))
    def body(s, k):
      return wrapped.step(s, jax.random.uniform(k, (batch, env.action_size), minval=-1.0,
                                                maxval=1.0)), None
    state, _ = jax.lax.scan(body, state, jax.random.split(k_act, steps))
    return state.obs
  fn = jax.jit(rollout).lower(jax.random.PRNGKey(0)).compile()
  jax.block_until_ready(fn(jax.random.PRNGKey(1)))  # warm
  return timed_rate(fn, batch, steps, jax.random.PRNGKey(2))


def _c_worker(args) -> int:
  xml, steps, frame_skip, seed = args
  model = mujoco.MjModel.from_xml_string(xml)
  data = mujoco.MjData(model)
  rng = np.random.default_rng(seed)
  lo, hi = model.actuator_ctrlrange.T
  for _ in range(steps):
    data.ctrl[:] = rng.uniform(lo, hi)
    mujoco.mj_step(model, data, nstep=frame_skip)
  return steps


def c_rate(xml: str, frame_skip: int, steps: int, procs: int) -> float:
  """MuJoCo C env steps/s with `procs` processes, each stepping its own copy of the model."""
  work = [(xml, steps, frame_skip, s) for s in range(procs)]
  if procs == 1:
    t0 = time.perf_counter()
    _c_worker(work[0])
    return steps / (time.perf_counter() - t0)
  with mp.get_context("spawn").Pool(procs) as pool:
    pool.map(_c_worker, [(xml, 10, frame_skip, 0)] * procs)  # start-up outside the timing
    t0 = time.perf_counter()
    total = sum(pool.map(_c_worker, work))
    return total / (time.perf_counter() - t0)


def main() -> None:
  tune_malloc()  # as experiments/run.py sets it (hirl_jax/runtime.py)
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--tasks", default="antmaze,antpush,antfall,pointmaze")
  p.add_argument("--batches", default="1,16,128")
  p.add_argument("--steps", type=int, default=200, help="env steps per env in the timed rollout")
  p.add_argument("--c-steps", type=int, default=2000)
  args = p.parse_args()
  jax.config.update("jax_compilation_cache_dir", None)  # compile times are cold
  cores = os.cpu_count() or 1
  print(f"jax {jax.__version__} on {jax.devices()[0].platform}, mujoco {mujoco.__version__}, "
        f"{cores} cores")
  hdr = (f"{'task':<10} {'batch':>5} {'mjx steps/s':>12} {'compile s':>9} {'C 1 core':>9} "
         f"{'C all cores':>11} {'mjx/C1':>7} {'mjx/Call':>8} {'brax steps/s':>12} "
         f"{'brax/mjx':>8}")
  print(hdr)
  for name in args.tasks.split(","):
    env = envs.make(name)
    xml = build_xml(env.task, env.config.physics)
    c1 = c_rate(xml, env.frame_skip, args.c_steps, 1)
    call = c_rate(xml, env.frame_skip, args.c_steps, cores)
    for b in [int(x) for x in args.batches.split(",")]:
      rate, comp = mjx_rate(env, b, args.steps)
      brate = brax_rate(env, b, args.steps)
      print(f"{name:<10} {b:>5} {rate:>12.0f} {comp:>9.1f} {c1:>9.0f} {call:>11.0f} "
            f"{rate / c1:>7.2f} {rate / call:>8.2f} {brate:>12.0f} {brate / rate:>8.2f}",
            flush=True)


if __name__ == "__main__":
  main()
