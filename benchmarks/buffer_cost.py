"""Replay buffer insert + sample cost against capacity: it should stay flat (O(batch)).

    python benchmarks/buffer_cost.py

Times one jitted step (insert 128 transitions, sample 100) at capacities from 1e3 to 1e6, with
the buffer donated so XLA updates it in place, as it is inside the trainer's scan.
"""

import functools
import time

import jax
import jax.numpy as jnp

from hirl_jax.buffer import buffer_add, buffer_init, buffer_sample
from hirl_jax.runtime import tune_malloc

ITEM = {"obs": jnp.zeros(30), "action": jnp.zeros(8), "reward": jnp.zeros(()),
        "next_obs": jnp.zeros(30)}


def cost_us(capacity: int, reps: int = 200) -> float:
  items = jax.tree.map(lambda x: jnp.ones((128,) + x.shape), ITEM)

  @functools.partial(jax.jit, donate_argnums=0)
  def many(buf, key):
    def body(carry, k):
      b = buffer_add(carry, items)
      return b, buffer_sample(b, k, 100)["reward"].sum()
    return jax.lax.scan(body, buf, jax.random.split(key, reps))

  buf, _ = jax.block_until_ready(many(buffer_init(ITEM, capacity), jax.random.PRNGKey(0)))
  t0 = time.perf_counter()
  jax.block_until_ready(many(buf, jax.random.PRNGKey(1)))
  return (time.perf_counter() - t0) / reps * 1e6


def main() -> None:
  tune_malloc()  # as experiments/run.py sets it (hirl_jax/runtime.py)
  base = None
  print(f"{'capacity':>10} {'us / (insert 128 + sample 100)':>32} {'vs 1e3':>7}")
  for cap in (1_000, 10_000, 100_000, 1_000_000):
    us = cost_us(cap)
    base = base or us
    print(f"{cap:>10} {us:>32.1f} {us / base:>7.2f}")


if __name__ == "__main__":
  main()
