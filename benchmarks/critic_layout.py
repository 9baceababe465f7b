"""Twin-critic layout: TD3 update steps with the fused critics (both critics' layers stacked,
one op per layer) against two plain MLPs, timed alternately in one process.

    python benchmarks/critic_layout.py [--rounds 7] [--steps 200]

Times `steps` low-level TD3 updates (critic step every update, actor step every 2nd, as the
trainer's schedule) at the paper's shapes: batch 100, 300-300 networks, Ant Maze's low level
(obs 30 + goal 15, action 8). Rounds alternate plain and fused, so machine drift hits both
alike; prints each round's updates/s and the median ratio fused / plain.
"""

from __future__ import annotations

import argparse
import time


import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from hirl_jax.learner import Batch, TD3Hyper, TD3Nets, actor_step, critic_step, td3_init  # noqa: E402
from hirl_jax.runtime import tune_malloc  # noqa: E402


def updates_fn(nets, steps, batch=100):
  hp = TD3Hyper()

  def body(st, k):
    k1, k2, k3, k4 = jax.random.split(k, 4)
    o = jax.random.normal(k1, (2, batch, nets.obs_size))
    b = Batch(obs=o[0], action=jax.random.uniform(k2, (batch, nets.action_size), minval=-1),
              reward=jax.random.normal(k3, (batch,)), next_obs=o[1], discount=jnp.ones(batch))
    st, _ = critic_step(nets, st, b, k4, hp)
    st, _ = critic_step(nets, st, b, k3, hp)
    st, _ = actor_step(nets, st, b.obs, hp)
    return st, None

  return jax.jit(lambda st, key: jax.lax.scan(body, st, jax.random.split(key, steps // 2))[0],
                 donate_argnums=0)


def main():
  tune_malloc()  # as experiments/run.py sets it (hirl_jax/runtime.py)
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--rounds", type=int, default=7)
  p.add_argument("--steps", type=int, default=200)
  a = p.parse_args()
  cases = {}
  for fused in (False, True):
    nets = TD3Nets(45, 8, (-30.0,) * 8, (30.0,) * 8, (300, 300), "huber", fused_critic=fused)
    st = jax.tree.map(jnp.copy, td3_init(nets, jax.random.PRNGKey(0), TD3Hyper()))  # unaliased, to donate
    f = updates_fn(nets, a.steps)
    st = jax.block_until_ready(f(st, jax.random.PRNGKey(1)))
    cases[fused] = [f, st, []]
  for r in range(a.rounds):
    for fused in (False, True):
      f, st, times = cases[fused]
      t = time.perf_counter()
      st = jax.block_until_ready(f(st, jax.random.PRNGKey(r)))
      times.append(time.perf_counter() - t)
      cases[fused][1] = st
  plain, fused = np.array(cases[False][2]), np.array(cases[True][2])
  print(f"{'round':>5} {'plain updates/s':>15} {'fused updates/s':>15} {'fused x':>7}")
  for r in range(a.rounds):
    print(f"{r:5d} {a.steps / plain[r]:15.0f} {a.steps / fused[r]:15.0f} {plain[r] / fused[r]:7.2f}")
  print(f"median: plain {a.steps / np.median(plain):.0f}, fused {a.steps / np.median(fused):.0f} "
        f"updates/s; fused is {np.median(plain / fused):.2f}x the plain layout's speed")


if __name__ == "__main__":
  main()
