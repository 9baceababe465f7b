"""`make run` until the trainer lands: a batch of random-action rollouts on one task.

    python experiments/demo.py [env=antmaze] [envs=16] [steps=200] [out=outputs/demo]

Prints env steps/s and where the ants went, and writes a top view with their tracks.
"""

import os
import sys
import time

import jax
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import envs  # noqa: E402
from envs.maze import interior_bounds  # noqa: E402
from envs.render import top_view  # noqa: E402
from envs.tasks import CELL, WALL  # noqa: E402

DEFAULTS = {"env": "antmaze", "envs": "16", "steps": "200", "out": "outputs/demo"}


def parse(argv):
  args = dict(DEFAULTS)
  for a in argv:
    key, sep, value = a.partition("=")
    if not sep or key not in DEFAULTS:
      sys.exit(f"demo: bad argument {a!r}; use key=value with key in {sorted(DEFAULTS)}")
    args[key] = value
  return args


def main(argv):
  args = parse(argv)
  env = envs.make(args["env"])
  n, steps = int(args["envs"]), int(args["steps"])

  def rollout(key):
    k_reset, k_act = jax.random.split(key)
    state = jax.vmap(env.reset)(jax.random.split(k_reset, n))
    def body(s, k):
      a = jax.random.uniform(k, (n, env.action_size), minval=env.action_low, maxval=env.action_high)
      s = jax.vmap(env.step)(s, a)
      return s, jax.vmap(env.position)(s)
    return jax.lax.scan(body, state, jax.random.split(k_act, steps))

  fn = jax.jit(rollout)
  t0 = time.perf_counter()
  jax.block_until_ready(fn(jax.random.PRNGKey(0)))
  compile_s = time.perf_counter() - t0
  t0 = time.perf_counter()
  final, track = jax.block_until_ready(fn(jax.random.PRNGKey(1)))
  rate = n * steps / (time.perf_counter() - t0)
  track = np.asarray(track)  # (steps, n, 3)
  moved = np.linalg.norm(track[-1, :, :2] - track[0, :, :2], axis=1)
  print(f"{args['env']}: {n} envs x {steps} random-action steps, {rate:.0f} env steps/s "
        f"(compile + first run {compile_s:.1f} s)")
  print(f"mean xy displacement {moved.mean():.2f}, mean distance to goal "
        f"{float(final.info['distance'].mean()):.2f}")

  os.makedirs(args["out"], exist_ok=True)
  fig, ax = plt.subplots(figsize=(5, 5))
  for i, j in env.task.cells(WALL):
    x, y = env.task.cell_center(i, j)
    ax.add_patch(plt.Rectangle((x - CELL / 2, y - CELL / 2), CELL, CELL, color="0.4"))
  for k in range(n):
    ax.plot(track[:, k, 0], track[:, k, 1], lw=0.8)
  xmin, xmax, ymin, ymax = interior_bounds(env.task)
  ax.set(xlim=(xmin - CELL, xmax + CELL), ylim=(ymin - CELL, ymax + CELL), aspect="equal",
         title=f"{args['env']}: {n} random-action tracks")
  path = os.path.join(args["out"], "tracks.png")
  fig.savefig(path, dpi=100)
  import imageio.v3 as iio
  iio.imwrite(os.path.join(args["out"], "top_view.png"), top_view(env, size=400))
  print(f"results in {os.path.abspath(args['out'])}/ (tracks.png, top_view.png)")


if __name__ == "__main__":
  main(sys.argv[1:])
