"""Learning comparison: HiRL against HIRO on the same task, budget and seeds.

    python benchmarks/hirl_vs_hiro.py [env=pointmaze] [seeds=4] [steps=60000] [other overrides]

Each algorithm runs all seeds vmapped with the runner's configs (experiments/configs). Prints,
per eval goal, every seed's final and best success for both, and how many seeds end at >= 0.8.
"""

import sys
import time


import jax  # noqa: E402
import numpy as np  # noqa: E402

from experiments.run import build, compose  # noqa: E402


def main(argv):
  over = {"env": "pointmaze", "seeds": "4", "steps": "60000"}
  over.update(a.split("=", 1) for a in argv)
  results = {}
  for algo in ("hiro", "hirl"):
    cfg = compose([f"{k}={v}" for k, v in {**over, "algo": algo}.items()])
    env, trainer, hyper, _ = build(cfg)
    keys = jax.random.split(jax.random.PRNGKey(cfg.seed), cfg.seeds)
    t = time.perf_counter()
    _, m = jax.jit(jax.vmap(trainer.train, in_axes=(0, None)))(keys, hyper)
    succ = np.asarray(m["success"])  # (seeds, blocks, goals)
    results[algo] = succ
    print(f"{algo}: {cfg.seeds} seeds x {trainer.cfg.total_steps} steps in "
          f"{time.perf_counter() - t:.0f} s", flush=True)
  names = env.eval_goal_names
  for gi, g in enumerate(names):
    print(f"\neval goal {g}")
    for algo, succ in results.items():
      final, best = succ[:, -1, gi], succ[:, :, gi].max(1)
      print(f"  {algo:5s} final {np.round(final, 2).tolist()} best {np.round(best, 2).tolist()} "
            f"seeds ending >= 0.8: {(final >= 0.8).sum()}/{len(final)} mean final {final.mean():.2f}")


if __name__ == "__main__":
  main(sys.argv[1:])
