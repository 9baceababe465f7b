"""Trainer throughput: env steps/s with all updates, update FLOP/s against a measured matmul peak,
cold compile time and peak memory.

    python benchmarks/train_throughput.py [--envs antmaze,pointmaze] [--seeds 1,10]
        [--iters 20] [--windows 3] [--algo hiro,hirl] [--set key=value ...] [--rss]
        [--no-compile] [--no-tune-malloc]

`--set` takes the algorithm's settings and TrainConfig's (`algos.setting_names`), and
`env.KEY=value` for the env (`envs.make` overrides, e.g. `--set env.timestep=0.02 --set
env.solref_timeconst=0.02`, Maze's physics before env_defaults=3).

For each task and seed count it times `iters` training iterations (collection and every update
the paper's schedule owes, no evaluation) inside one jitted scan, then the updates alone, and
counts the updates' matmul FLOPs analytically (forward 2 m n k; a backward pass twice that, or
once when only the input gradient is needed; the correction's first layer as it runs, shared
across candidates and steps unless `--set shared_first_layer=false`). The peer figures, measured in the same run:
a 1024^3 f32 matmul (the machine's practical peak), the same-shape matmul chain the updates
run (batch 100 through 300 x 300 layers), and --seeds 10 against 10 x 1 seed.
`--rss` reruns each case in a fresh process and reports its peak RSS. Each algorithm after the
first is also reported as a cost ratio against the first (HiRL against HIRO by default). HiRL
is timed in its student phase (its costliest: the student's updates run beside the high
level's). Like experiments/run.py it first sets `hirl_jax.runtime.tune_malloc()`;
`--no-tune-malloc` leaves glibc's defaults (benchmarks/malloc_tuning.py compares the two).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import resource
import subprocess
import sys
import time


import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import envs  # noqa: E402
from hirl_jax.runtime import tune_malloc  # noqa: E402
from hirl_jax import algos  # noqa: E402
from hirl_jax.train import Hyper, make_train, vmap_seeds  # noqa: E402
from benchmarks.common import mlp_flops, timed, matmul_peaks

# Task settings for the benchmark: each task's runner config (experiments/configs/env).
TASK_CFG = {
    "antmaze": dict(env={}, train={}, hyper=Hyper()),
    "pointmaze": dict(env={"episode_length": 100},
                      train=dict(num_envs=4, update_ratio=0.5, hidden_lo=(128, 128),
                                 hidden_hi=(128, 128)), hyper=None),
}


def update_flops(tr) -> float:
  """Matmul FLOPs of one iteration's updates (per seed)."""
  cfg, b = tr.cfg, tr.cfg.batch_size

  def level(nets, n_critic):
    a = mlp_flops([nets.obs_size, *nets.hidden, nets.action_size])
    c = mlp_flops([nets.obs_size + nets.action_size, *nets.hidden, 1])
    critic_step = b * (a + 2 * c + 3 * 2 * c)  # target actor, target twins, online twins fwd+bwd
    actor_step = b * (3 * a + 2 * c)  # actor fwd+bwd, Q1 fwd + input gradient
    return n_critic * critic_step + n_critic // cfg.policy_delay * actor_step, a

  lo, a_lo = level(tr.lo_nets, tr.n_lo_updates)
  total = lo
  algo = tr.algo
  if cfg.hierarchical:
    hi, _ = level(tr.hi_nets, tr.n_hi_updates)
    total += hi
  if isinstance(algo, algos.Hiro) and algo.relabel:
    n = tr.lo_nets
    k = 2 + algo.correction_random  # hiro.correction_candidates: stored goal, s_{t+c} - s_t, draws
    rows = b * k * cfg.c  # the correction's forward pass: k candidates x c steps
    if algo.shared_first_layer:  # first layer on b c per-step rows and b k per-candidate rows
      first = 2 * n.hidden[0] * (b * cfg.c * n.obs_size + b * k * len(tr.dims))
      one = first + rows * mlp_flops([*n.hidden, n.action_size])
    else:
      one = rows * a_lo
    total += tr.n_hi_updates * one
  if isinstance(algo, algos.HiRL):  # algos.HiRL.update_high: the student's own TD3 steps, plus
    h = tr.hi_nets  # the teacher's twin Q and actor on its batch (eq. 9, eq. 6)
    c_hi = mlp_flops([h.obs_size + h.action_size, *h.hidden, 1])
    a_hi = mlp_flops([h.obs_size, *h.hidden, h.action_size])
    total += hi + b * (tr.n_hi_updates * 2 * c_hi + tr.n_hi_updates // cfg.policy_delay * a_hi)
  return float(total)


def build(task, algo, sets):
  spec = TASK_CFG[task]
  env_kw, kw = dict(spec["env"]), dict(spec["train"])
  for s in sets:
    k, v = s.split("=", 1)
    if k.startswith("env."):  # an envs.make override, e.g. env.timestep=0.02
      env_kw[k[4:]] = json.loads(v)
      continue
    default = algos.setting_default(algo, k)
    kw[k] = tuple(json.loads(v)) if isinstance(default, tuple) else type(default)(json.loads(v))
  env = envs.make(task, **env_kw)
  steps = 2 * 10 * kw.get("num_envs", 1)
  total = steps
  if isinstance(algos.get_algo(algo), algos.HiRL):  # a (nominal) budget that one phase fits, which
    total = 2 * steps                # the config requires; the student's updates run at every t
    kw = {"t_init": steps, "t_student": steps, **kw}
  cfg = algos.train_config(algo, total_steps=total, eval_every=steps, eval_episodes=1,
                           warmup_steps=0, **kw)
  hyper = spec["hyper"] or Hyper()
  return env, make_train(env, cfg), hyper


def run_case(task, algo, seeds, iters, sets, windows=3):
  """One case: its env steps/s per seed (the best of `windows` timed calls of `iters`
  iterations; `window_sps` holds each call's), update FLOP/s, faults, compile time, RSS."""
  env, tr, hyper = build(task, algo, sets)
  keys = jax.random.split(jax.random.PRNGKey(0), seeds)
  init = jax.jit(vmap_seeds(tr.init))
  st = init(keys, hyper)

  def train_iters(st):
    its = jnp.arange(iters)
    return jax.lax.scan(vmap_seeds(tr.iteration), st, its)[0]

  t_phase = getattr(tr.algo, "t_init", 0)  # inside HiRL's student phase (build's t_init)

  def updates_only(st):
    def body(s, k):
      s2, _ = vmap_seeds(lambda s, k: tr._update(s, k, t_phase), (0, 0))(
          s, jax.random.split(k, seeds))
      return s2, None
    return jax.lax.scan(body, st, jax.random.split(jax.random.PRNGKey(1), iters))[0]

  f_train = jax.jit(train_iters, donate_argnums=0)
  t0 = time.perf_counter()
  f_train = f_train.lower(st).compile()
  compile_s = time.perf_counter() - t0
  st = f_train(st)  # fills the buffers a little
  faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
  times = []
  t_train, st = timed(f_train, st, donated=True, reps=windows, times=times)
  faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults  # over 1 + windows calls
  t_upd, _ = timed(jax.jit(updates_only, donate_argnums=0), st, donated=True)
  steps = iters * tr.cfg.steps_per_iter
  return dict(task=task, seeds=seeds, sps_per_seed=steps / t_train,
              window_sps=[steps / t for t in times],
              faults_per_step=faults / ((1 + windows) * steps * seeds),
              flops=update_flops(tr) * iters * seeds / t_upd, upd_frac=t_upd / t_train,
              compile_s=compile_s, rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)


def cold_compile(task, algo, seeds, sets):
  """Compile time of the whole `train` program, vmapped over seeds, with no cache."""
  jax.config.update("jax_enable_compilation_cache", False)
  env, tr, hyper = build(task, algo, sets)
  keys = jax.random.split(jax.random.PRNGKey(0), seeds)
  t = time.perf_counter()
  jax.jit(vmap_seeds(tr.train)).lower(keys, hyper).compile()
  return time.perf_counter() - t


def main():
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--envs", default="antmaze,pointmaze")
  p.add_argument("--seeds", default="1,10")
  p.add_argument("--iters", type=int, default=20)
  p.add_argument("--algo", default="hiro,hirl", help="comma-separated; the first is the peer")
  p.add_argument("--set", action="append", default=[],
                 help="setting=json value (algos.setting_names), or env.KEY=json value")
  p.add_argument("--rss", action="store_true", help="peak RSS per case, each in a fresh process")
  p.add_argument("--no-compile", action="store_true", help="skip the cold-compile figures")
  p.add_argument("--no-tune-malloc", action="store_true",
                 help="leave glibc malloc's defaults (hirl_jax.runtime.tune_malloc)")
  p.add_argument("--windows", type=int, default=3,
                 help="timed calls of --iters iterations per case; the best is reported")
  p.add_argument("--case", help=argparse.SUPPRESS)  # internal: one case as JSON, for --rss
  a = p.parse_args()
  if not a.no_tune_malloc:
    tune_malloc()
  if a.case:
    c = json.loads(a.case)
    print(json.dumps(run_case(c["task"], c["algo"], c["seeds"], a.iters, a.set, a.windows)))
    return
  names = a.algo.split(",")
  big, small = matmul_peaks()
  print(f"matmul peak (1024^3 f32): {big / 1e9:.1f} GFLOP/s; "
        f"batch-100 300x300 chain: {small / 1e9:.1f} GFLOP/s ({small / big:.0%} of peak)")
  print(f"{'task':10s} {'algo':6s} {'seeds':>5s} {'env steps/s/seed':>16s} {'updates GFLOP/s':>15s} "
        f"{'% peak':>6s} {'% chain':>7s} {'upd share':>9s} {'compile s':>9s} {'RSS MB':>7s}")
  for task in a.envs.split(","):
    res = {}
    for algo in names:
      for seeds in (int(s) for s in a.seeds.split(",")):
        if a.rss:
          case = json.dumps({"task": task, "algo": algo, "seeds": seeds})
          cmd = [sys.executable, __file__, "--case", case, "--iters", str(a.iters),
                 "--windows", str(a.windows)]
          cmd += ["--no-tune-malloc"] if a.no_tune_malloc else []
          cmd += sum((["--set", s] for s in a.set), [])
          r = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True)
                         .stdout.strip().splitlines()[-1])
        else:
          r = run_case(task, algo, seeds, a.iters, a.set, a.windows)
        res[algo, seeds] = r
        print(f"{task:10s} {algo:6s} {seeds:5d} {r['sps_per_seed']:16.1f} "
              f"{r['flops'] / 1e9:15.1f} {r['flops'] / big:6.0%} {r['flops'] / small:7.0%} "
              f"{r['upd_frac']:9.0%} {r['compile_s']:9.1f} "
              f"{r['rss_mb'] if a.rss else float('nan'):7.0f}", flush=True)
        one = res.get((algo, 1))
        if seeds > 1 and one:
          # 10 runs of 1 seed on this machine take 10x one run's time: compare total env steps/s
          print(f"{'':10s} {algo}: {seeds} seeds vmapped vs {seeds} runs of 1 seed: "
                f"{r['sps_per_seed'] * seeds / one['sps_per_seed']:.2f}x the total env steps/s")
    for algo in names[1:]:
      for seeds in (int(s) for s in a.seeds.split(",")):
        peer, r = res[names[0], seeds], res[algo, seeds]
        print(f"{task}: {algo} costs {peer['sps_per_seed'] / r['sps_per_seed']:.2f}x "
              f"{names[0]}'s time per env step at {seeds} seed(s)")
  if not a.no_compile:
    for task in a.envs.split(","):
      s = int(a.seeds.split(",")[0])
      print(f"cold compile of the whole train program, {task}, {names[0]}, {s} seed(s): "
            f"{cold_compile(task, names[0], s, a.set):.1f} s")


if __name__ == "__main__":
  main()
