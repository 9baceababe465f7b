"""Does a trained state train slower? Trainer iterations from a run folder's last checkpoint
against a fresh state of the same trainer, measured in the same process.

    python benchmarks/state_cost.py RUN_DIR [--seed 0] [--iters 100]

The physics' cost can depend on the state (MJX's solver stops early on easy contacts), so a
walking ant might step slower than a standing one. This times `iters` training iterations
(collection of every env and all the updates the schedule owes, no evaluation) from the
checkpoint's state of one seed, and from a fresh `init` of the same trainer after `iters`
iterations to fill its buffer. Both start past the warm-up, so both run every update. Each
figure is the best of 2 timed calls after a warm call.
"""

from __future__ import annotations

import argparse
import time


import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

from hirl_jax import load_policy  # noqa: E402
from hirl_jax.runtime import tune_malloc  # noqa: E402


def main():
  tune_malloc()  # as experiments/run.py sets it (hirl_jax/runtime.py)
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("run", help="a run folder of experiments/run.py (hierarchical or td3)")
  p.add_argument("--seed", type=int, default=0)
  p.add_argument("--iters", type=int, default=100)
  a = p.parse_args()
  policy = load_policy(a.run, seed=a.seed)
  tr, trained = policy.trainer, policy.state
  past_warmup = -(-tr.cfg.warmup_steps // tr.cfg.steps_per_iter) + a.iters

  def iterations(st):
    its = past_warmup + jnp.arange(a.iters)
    return jax.lax.scan(lambda s, i: (tr.iteration(s, i)[0], None), st, its)[0]

  run = jax.jit(iterations)
  fresh = run(jax.jit(tr.init)(jax.random.PRNGKey(a.seed + 1), trained.hyper))

  def best_seconds(st):
    jax.block_until_ready(run(st))
    times = []
    for _ in range(2):
      t = time.perf_counter()
      jax.block_until_ready(run(st))
      times.append(time.perf_counter() - t)
    return min(times)

  steps = a.iters * tr.cfg.steps_per_iter
  rates = {}
  for name, st in ((f"checkpoint {policy.checkpoint} of {a.run}", trained),
                   ("fresh state, buffer filled by the same iterations", fresh)):
    rates[name] = steps / best_seconds(st)
    print(f"{name}: {rates[name]:.0f} env steps/s ({tr.cfg.num_envs} envs, "
          f"{a.iters} iterations)", flush=True)
  r = list(rates.values())
  print(f"trained / fresh: {r[0] / r[1]:.2f}x the env steps/s")


if __name__ == "__main__":
  main()
