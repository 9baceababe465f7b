"""HIRO (Nachum et al., 2018; docs/tasks.md §2): the two-level hierarchy with TD3 at both levels and the
off-policy correction, which relabels each sampled high-level transition's subgoal with the
candidate that best explains the stored low-level actions under the current low level.

    Hiro()               # algo=hiro
    Hiro(relabel=False)  # algo=hiro_norelabel, the paper's ablation
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax
import jax.numpy as jnp

from hirl_jax import hiro
from hirl_jax.algos.two_level import TwoLevel


def corrected_rows(fraction: float, batch: int) -> int:
  """How many of a `batch`-row high-level batch `correction_fraction` relabels (at least 1)."""
  return min(batch, max(1, round(fraction * batch)))


@dataclasses.dataclass(frozen=True)
class Hiro(TwoLevel):
  name: str = "hiro"
  relabel: bool = True  # the off-policy correction (False: the stored subgoals)
  correction_random: int = 8  # random candidates besides the stored goal and s_{t+c} - s_t
  # (docs/tasks.md §2: 8); fewer are cheaper (docs/schedules.md, "Fewer correction candidates")
  correction_fraction: float = 1.0  # the share of each high-level batch the correction relabels
  # (docs/tasks.md §2: all of it); the other rows keep their stored goals (docs/schedules.md)
  shared_first_layer: bool = True  # the correction's first layer from per-step and per-candidate
  # parts, not from 100x10x10 built inputs (same maths up to rounding; hiro.correction_first_layer)

  variant_fields: ClassVar[tuple[str, ...]] = ("relabel",)

  def validate(self, env, cfg) -> None:
    super().validate(env, cfg)
    if self.correction_random < 0:
      raise ValueError(f"correction_random={self.correction_random!r}: must be >= 0")
    if not 0 < self.correction_fraction <= 1:
      raise ValueError(f"correction_fraction={self.correction_fraction!r}: must be in (0, 1]")

  def high_batch(self, tr, st, rows, key):
    """The stored rows with (a `correction_fraction` share of) their subgoals relabeled under
    the current low-level policy."""
    if not self.relabel:
      return super().high_batch(tr, st, rows, key)
    g = rows["subgoal"]
    policy = (tr.lo_nets.act_split(st.lo.actor) if self.shared_first_layer
              else (lambda x: tr.lo_nets.act(st.lo.actor, x)))
    n = corrected_rows(self.correction_fraction, g.shape[0])  # rows are uniform draws, so the
    with jax.named_scope("correction"):                       # first n are a uniform subset
      fixed = hiro.off_policy_correction(key, g[:n], rows["states"][:n], rows["actions"][:n],
                                         policy, tr.dims, tr.limits, self.correction_random)
    g = fixed if n == g.shape[0] else jnp.concatenate([fixed, g[n:]], 0)
    return super().high_batch(tr, st, {**rows, "subgoal": g}, key)
