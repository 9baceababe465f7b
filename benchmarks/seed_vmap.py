"""One seed, vmapped or not: training iterations under `jax.vmap` over a seed axis of 1 (what the
runner used to run) against `hirl_jax.train.vmap_seeds`, which runs a single seed
unbatched, timed alternately in one process.

    python benchmarks/seed_vmap.py [--env antmaze] [--algo hiro] [--rounds 7] [--iters 10]
        [--set key=value ...]

Each round times `iters` training iterations (collection and every update the paper's schedule
owes, no evaluation) in one jitted scan, best of 3 calls, first under `jax.vmap` and then under
`vmap_seeds`. Rounds alternate so that the machine's drift hits both alike; prints each round's
env steps/s and the median ratio unbatched / vmapped. `--set` takes TrainConfig fields as in
train_throughput.py (e.g. the fast schedule's `--set 'goal_space="xy"' --set hidden_lo=[128,128]`).
"""

from __future__ import annotations

import argparse


import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from hirl_jax.train import vmap_seeds  # noqa: E402
from benchmarks.common import timed
from benchmarks.train_throughput import build
from hirl_jax.runtime import tune_malloc  # noqa: E402


def main():
  tune_malloc()  # as experiments/run.py sets it (hirl_jax/runtime.py)
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--env", default="antmaze")
  p.add_argument("--algo", default="hiro")
  p.add_argument("--rounds", type=int, default=7)
  p.add_argument("--iters", type=int, default=10)
  p.add_argument("--set", action="append", default=[], help="TrainConfig field=json value")
  a = p.parse_args()
  env, tr, hyper = build(a.env, a.algo, a.set)
  keys = jax.random.split(jax.random.PRNGKey(0), 1)
  st = jax.jit(jax.vmap(tr.init, in_axes=(0, None)))(keys, hyper)

  def program(vmap):
    def run(st):
      return jax.lax.scan(vmap(tr.iteration, in_axes=(0, None)), st, jnp.arange(a.iters))[0]
    return jax.jit(run, donate_argnums=0)

  programs = {"vmap": program(jax.vmap), "unbatched": program(vmap_seeds)}
  st = programs["vmap"](st)  # fills the buffers a little
  steps = a.iters * tr.cfg.steps_per_iter
  ratios = []
  print(f"{a.env}, {a.algo}, 1 seed, {steps} env steps per call; env steps/s:")
  for r in range(a.rounds):
    sps = {}
    for name, f in programs.items():
      t, st = timed(f, st, donated=True)
      sps[name] = steps / t
    ratios.append(sps["unbatched"] / sps["vmap"])
    print(f"round {r}: vmap over 1 seed {sps['vmap']:7.1f}, unbatched {sps['unbatched']:7.1f}, "
          f"ratio {ratios[-1]:.2f}", flush=True)
  print(f"median ratio unbatched / vmapped: {np.median(ratios):.2f} "
        f"(min {min(ratios):.2f}, max {max(ratios):.2f}, {a.rounds} rounds)")


if __name__ == "__main__":
  main()
