"""Where the paper schedule's update time goes: each part of HIRO's updates alone, at the
paper's shapes (batch 100, 300-300 networks, Ant Maze's low level: obs 30 + goal 15, action 8),
as a FLOP rate against the 1024^3 matmul peak measured in the same run.

    python benchmarks/update_parts.py [--steps 200] [--rounds 5]

Parts: a low-level critic step, an actor step (each `steps` times in one jitted scan), the
off-policy correction's forward pass alone (10,000 rows: 100 x 10 candidates x 10 steps),
the same forward pass on the correction's own inputs (its candidates' goal sequences and low-level
inputs built first), the whole correction (candidates, goal sequence, scores, argmax), and the
whole correction with its first layer built from per-step and per-candidate parts
(`hiro.FirstLayerSplit`, the trainer's `shared_first_layer`; its GFLOP/s column still counts the
materialised forward pass's FLOPs, so it reads as the rate of the same work). The
rounds alternate between the parts, so the machine's drift falls on all of them alike; prints
each part's median and range over the rounds, in ms per call, and the median in % of the peak.
"""

from __future__ import annotations

import argparse


import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from hirl_jax import hiro  # noqa: E402
from hirl_jax.learner import Batch, TD3Hyper, TD3Nets, actor_step, critic_step, td3_init  # noqa: E402
from benchmarks.common import matmul_peaks, mlp_flops, timed
from hirl_jax.runtime import tune_malloc  # noqa: E402


def main():
  tune_malloc()  # as experiments/run.py sets it (hirl_jax/runtime.py)
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--steps", type=int, default=200)
  p.add_argument("--rounds", type=int, default=5)
  a = p.parse_args()
  nets, hp, b, n = TD3Nets(45, 8, (-30.0,) * 8, (30.0,) * 8), TD3Hyper(), 100, a.steps
  st = td3_init(nets, jax.random.PRNGKey(0), hp)
  o = jax.random.normal(jax.random.PRNGKey(1), (2, b, 45))
  batch = Batch(obs=o[0], action=jnp.zeros((b, 8)), reward=jnp.zeros(b), next_obs=o[1],
                discount=jnp.ones(b))
  keys = jax.random.split(jax.random.PRNGKey(2), n)
  af, cf = mlp_flops([45, 300, 300, 8]), mlp_flops([53, 300, 300, 1])

  def scan(step):
    return jax.jit(lambda s: jax.lax.scan(lambda s, k: (step(s, k)[0], None), s, keys)[0])

  pol = lambda x: nets.act(st.actor, x)
  states = jax.random.normal(jax.random.PRNGKey(4), (b, 11, 30))
  acts = jax.random.normal(jax.random.PRNGKey(6), (b, 10, 8))
  x = jax.random.normal(jax.random.PRNGKey(3), (b, 10, 10, 45))
  dims, lim = np.arange(15), hiro.GOAL_LIMITS_15D
  reps = 20

  def correction_inputs(c, k):  # what correction_scores feeds the low-level policy
    cands = hiro.correction_candidates(k, jnp.zeros((b, 15)) + c, states[:, 0], states[:, -1],
                                       dims, lim)
    return hiro.correction_inputs(cands, states[:, :-1], dims)

  def repeated(f):  # reps calls in one scan, each fed by the last so none is hoisted
    return jax.jit(lambda: jax.lax.scan(lambda c, k: (c + 1e-9 * f(c, k).sum(), None), 0.0,
                                        jax.random.split(jax.random.PRNGKey(5), reps))[0])

  parts = [
      ("low-level critic step", scan(lambda s, k: critic_step(nets, s, batch, k, hp)), (st,),
       n, b * (af + 8 * cf)),
      ("actor step", scan(lambda s, k: actor_step(nets, s, batch.obs, hp)), (st,), n,
       b * (3 * af + 2 * cf)),
      ("correction: forward pass only", repeated(lambda c, k: pol(x + c)), (), reps,
       b * 100 * af),
      ("correction: forward on its inputs", repeated(lambda c, k: pol(correction_inputs(c, k))),
       (), reps, b * 100 * af),
      ("correction: whole", repeated(lambda c, k: hiro.off_policy_correction(
          k, jnp.zeros((b, 15)) + c, states, acts, pol, dims, lim)), (), reps, b * 100 * af),
      ("correction: whole, shared layer 1", repeated(lambda c, k: hiro.off_policy_correction(
          k, jnp.zeros((b, 15)) + c, states, acts, nets.act_split(st.actor), dims, lim)), (),
       reps, b * 100 * af),
  ]
  big, _ = matmul_peaks()
  times = {name: [] for name, *_ in parts}
  for _ in range(a.rounds):
    for name, f, args, calls, _ in parts:
      times[name].append(timed(f, *args)[0] / calls)
  print(f"matmul peak (1024^3 f32): {big / 1e9:.1f} GFLOP/s; "
        f"median of {a.rounds} alternating rounds")
  print(f"{'part':34s} {'ms per call':>11s} {'(range)':>15s} {'GFLOP/s':>8s} {'% peak':>6s}")
  for name, _, _, _, flops in parts:
    t = float(np.median(times[name]))
    lo, hi = min(times[name]) * 1e3, max(times[name]) * 1e3
    print(f"{name:34s} {t * 1e3:11.3f} {f'({lo:.2f}-{hi:.2f})':>15s} {flops / t / 1e9:8.1f} "
          f"{flops / t / big:6.0%}")


if __name__ == "__main__":
  main()
