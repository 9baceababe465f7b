"""Fixed-capacity ring replay buffers held in pytrees.

Insert and sample touch only the rows they write or read (O(batch), whatever the capacity), and
sampling draws only filled slots.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class ReplayBuffer:
  """`data` is any pytree whose leaves have a leading axis of length `capacity`."""

  data: Any
  ptr: jax.Array  # next row to write
  size: jax.Array  # rows filled so far (saturates at capacity)

  @property
  def capacity(self) -> int:
    return jax.tree.leaves(self.data)[0].shape[0]


def buffer_init(example: Any, capacity: int) -> ReplayBuffer:
  """An empty buffer for items shaped like `example` (one item, no batch axis)."""
  data = jax.tree.map(lambda x: jnp.zeros((capacity,) + jnp.shape(x), jnp.asarray(x).dtype),
                      example)
  return ReplayBuffer(data=data, ptr=jnp.zeros((), jnp.int32), size=jnp.zeros((), jnp.int32))


def buffer_add(buf: ReplayBuffer, items: Any) -> ReplayBuffer:
  """Writes a batch of items (leading axis n <= capacity) at the ring's head, wrapping around."""
  n = jax.tree.leaves(items)[0].shape[0]
  cap = buf.capacity
  if n > cap:
    raise ValueError(f"buffer_add: batch of {n} items exceeds the capacity {cap}")
  rows = (buf.ptr + jnp.arange(n)) % cap
  data = jax.tree.map(lambda d, x: d.at[rows].set(x.astype(d.dtype)), buf.data, items)
  return buf.replace(data=data, ptr=(buf.ptr + n) % cap, size=jnp.minimum(buf.size + n, cap))


def buffer_sample(buf: ReplayBuffer, key: jax.Array, batch: int) -> Any:
  """`batch` items drawn uniformly, with replacement, from the filled rows (needs size >= 1)."""
  rows = jax.random.randint(key, (batch,), 0, jnp.maximum(buf.size, 1))
  return jax.tree.map(lambda d: d[rows], buf.data)


def buffer_sample_recent(buf: ReplayBuffer, key: jax.Array, batch: int, window: int) -> Any:
  """`batch` items drawn uniformly from the `window` most recently written rows."""
  age = jax.random.randint(key, (batch,), 0, jnp.maximum(jnp.minimum(buf.size, window), 1))
  rows = (buf.ptr - 1 - age) % buf.capacity
  return jax.tree.map(lambda d: d[rows], buf.data)
