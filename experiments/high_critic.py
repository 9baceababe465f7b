"""What a trained hierarchy's high level thinks at the start: its subgoal and its critic's values.

    python experiments/high_critic.py OUT [--seed S] [--grid N]

For each eval goal, at an eval reset (its start state), prints the high level's noise-free
subgoal π_h(s, goal), its twin critics' Q1, Q2 of that subgoal, and the lowest and highest Q1 over
an N x N grid of subgoals spanning the goal box on the subgoal's first two dimensions (the others
at π_h's values). Made to look at HAC's bounded critics (−bound σ(f), in [−bound, 0]): a critic
whose every value sits at 0, the bound's optimistic end, has a saturated sigmoid and no gradient
left (docs/results/point/README.md), but it reads any hierarchical run's checkpoint.
"""

import argparse
import sys


def probe(out: str, seed: int = 0, grid: int = 5) -> list[dict]:
  """Per eval goal: {"goal", "subgoal", "q1", "q2", "grid_min", "grid_max"} (see the module)."""
  import jax
  import jax.numpy as jnp
  import numpy as np

  from hirl_jax import load_policy

  pol = load_policy(out, seed)
  if not pol.hierarchical:
    raise ValueError(f"{out!r}: algo {pol.trainer.algo.name if pol.trainer else 'brax'} has no "
                     "high level to probe")
  tr, st, env = pol.trainer, pol.state, pol.env
  nets = tr.hi_nets
  lim = np.asarray(nets.high)
  axes = [np.linspace(-lim[d], lim[d], grid) for d in (0, 1)]
  rows = []
  for goal in env.eval_goals:
    obs = tr._reset(jax.random.PRNGKey(0), goal).obs
    flat = jnp.concatenate([obs, goal])[None]
    a = nets.act(st.hi.actor, flat)
    q1, q2 = nets.q(st.hi.critic, flat, a)
    cand = np.repeat(np.asarray(a), grid * grid, 0)
    cand[:, 0], cand[:, 1] = [m.ravel() for m in np.meshgrid(*axes)]
    qg = nets.q1(st.hi.critic, jnp.repeat(flat, grid * grid, 0), jnp.asarray(cand))
    rows.append({"goal": np.asarray(goal).tolist(), "subgoal": np.asarray(a[0]).tolist(),
                 "q1": float(q1[0]), "q2": float(q2[0]),
                 "grid_min": float(qg.min()), "grid_max": float(qg.max())})
  return rows


def main(argv):
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("out")
  p.add_argument("--seed", type=int, default=0)
  p.add_argument("--grid", type=int, default=5, help="subgoals per axis of the grid")
  a = p.parse_args(argv)
  if a.grid < 2:
    print(f"high_critic.py: --grid {a.grid}: must be at least 2", file=sys.stderr)
    return 2
  try:
    rows = probe(a.out, a.seed, a.grid)
  except ValueError as e:
    print(f"high_critic.py: {e}", file=sys.stderr)
    return 2
  for r in rows:
    print(f"goal {r['goal']}: subgoal {[round(x, 2) for x in r['subgoal'][:4]]}"
          f"{' ...' if len(r['subgoal']) > 4 else ''}, Q1 {r['q1']:.3g}, Q2 {r['q2']:.3g}; "
          f"Q1 over a {a.grid}x{a.grid} subgoal grid {r['grid_min']:.3g} to {r['grid_max']:.3g}")
  return 0


if __name__ == "__main__":
  sys.exit(main(sys.argv[1:]))
