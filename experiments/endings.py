"""How a checkpoint's evaluation episodes end: which failures never got there, which got there
and left, and which ended with the ant on its back.

    python experiments/endings.py OUT [--step K] [--seed S] [--episodes N] [--key K] [--xy]
        [--physics run|reference|c] [--integrator Euler|RK4] [--timestep DT]

Loads checkpoint K of a run folder (run.py's index: evaluation blocks; default the last) and
runs the run's own evaluation (`Trainer.eval_rollout`: noise-free episodes per eval goal, the
high level choosing every subgoal) with --episodes per goal (default 50, the reference's count), under
PRNGKey(--key). `--physics reference` runs the same episodes (the same starts, the same
policy, one control step at a time through `Trainer.policy_step`) in MuJoCo C with the reference's
reference physics (envs/reference.py: HIRO's layout, RK4 at 0.02 s, every geom colliding), and
`--physics c` in MuJoCo C with the run's own model (its MJX physics settings), so a policy
trained on the MJX model can be read under the physics it stands for; `--integrator` swaps the
C model's integrator (Euler or RK4) and keeps the rest of it; `--timestep` steps the C model at
DT seconds (a divisor of the control period) with its contacts and joint limits as stiff as
before (`with_timestep`). Each episode is one of:

  success          within the success radius at the last step (the evaluation's success)
  reached, left    within it at some step, not at the last
  on its back      never within it, the ant's torso upside down at the last step (its body
                   z-axis pointing below the horizontal; ant tasks only)
  never reached    never within it, upright (or not an ant)

Prints, per eval goal, the count of each with its median final distance and mean final (x, y),
and the median step at which successful episodes first got within the radius; --xy also lists
the failed episodes' final (x, y). A flipped ant cannot right itself and no episode ends
early (docs/tasks.md §1), so an episode whose ant flips is lost from there on.
"""

import argparse
import copy
import os
import sys

import numpy as np


KINDS = ("success", "reached, left", "on its back", "never reached")


def torso_up(quat) -> np.ndarray:
  """The world-z component of the body z-axis of unit quaternions (..., 4) in MuJoCo's (w, x, y,
  z) order: 1 upright, -1 upside down."""
  q = np.asarray(quat, dtype=np.float64)
  return 1.0 - 2.0 * (q[..., 1] ** 2 + q[..., 2] ** 2)


def classify(success, distance, up, radius) -> np.ndarray:
  """Each episode's index into KINDS. success (N,) bool at the last step; distance (T, N) after
  every env step; up (N,) the torso's up component at the last step, or None (not an ant)."""
  success = np.asarray(success, bool)
  reached = (np.asarray(distance) < radius).any(0)
  back = np.zeros_like(success) if up is None else np.asarray(up) < 0
  return np.where(success, 0, np.where(reached, 1, np.where(back, 2, 3)))


PHYSICS = ("run", "reference", "c")


def c_obs(env, data, t: int) -> np.ndarray:
  """The env's observation (docs/tasks.md §1.2, `MazeEnv._obs`) from MuJoCo C data after t steps."""
  return np.concatenate([data.qpos[: env._robot_nq], data.qvel[: env._robot_nv],
                         [0.001 * t]]).astype(np.float32)


def rollout_c(env, trainer, st, model, starts, goals, record):
  """Episodes from `starts` (the env's reset states, batched) towards `goals` (N, goal size),
  stepped in MuJoCo C with `model`, the noise-free policy acting through `trainer.policy_step`
  for every episode at once; returns success at the last step (N,) and `record(qpos, distance,
  subgoal)` (the subgoal acted on in the step) with the observation ("obs", the policy's next
  input) after every env step, stacked on a leading time axis."""
  import jax
  import jax.numpy as jnp
  import mujoco

  n = goals.shape[0]
  skip = round(env.dt / model.opt.timestep)
  qpos, qvel = np.asarray(starts.data.qpos, np.float64), np.asarray(starts.data.qvel, np.float64)
  datas = []
  for i in range(n):
    d = mujoco.MjData(model)
    d.qpos[:], d.qvel[:] = qpos[i], qvel[i]
    mujoco.mj_forward(model, d)
    datas.append(d)
  act = jax.jit(jax.vmap(lambda c, o, g: trainer.policy_step(st, c, o, g)))
  carry = jax.vmap(lambda _: trainer.policy_init())(jnp.arange(n))
  lo, hi = np.asarray(env.action_low, np.float64), np.asarray(env.action_high, np.float64)
  dims, radius = env.task.goal_dims, env.config.success_radius
  goals = np.asarray(goals, np.float64)
  rec, obs = [], np.stack([c_obs(env, d, 0) for d in datas])
  for t in range(env.config.episode_length):
    a, carry = act(carry, jnp.asarray(obs), jnp.asarray(goals, jnp.float32))
    a = np.clip(np.asarray(a, np.float64), lo, hi)
    for d, ai in zip(datas, a):
      d.ctrl[:] = ai
      mujoco.mj_step(model, d, nstep=skip)
    q = np.stack([d.qpos.copy() for d in datas])
    obs = np.stack([c_obs(env, d, t + 1) for d in datas])
    rec.append({**record(q, np.linalg.norm(q[:, :dims] - goals, axis=1),
                         np.asarray(carry.subgoal)), "obs": obs})
  rec = {k: np.stack([r[k] for r in rec]) for k in rec[0]}
  return rec["distance"][-1] < radius, rec


INTEGRATORS = ("Euler", "RK4")
# MjModel fields whose rows are solref (time constant, damping ratio) pairs
SOLREF_FIELDS = ("geom_solref", "pair_solref", "pair_solreffriction", "jnt_solref", "eq_solref",
                 "tendon_solref_lim", "tendon_solref_fri", "dof_solref", "flex_solref")


def with_timestep(model, dt: float):
  """A copy of MuJoCo C `model` stepped at `dt` seconds, its contacts and limits as stiff as they
  were: MuJoCo raises a solref time constant below 2 x timestep to 2 x timestep, so every time
  constant below 2 x the model's own timestep is set to that first (at 0.02 s a 0.02 acts as
  0.04, and keeps acting as 0.04 at 0.01 s). Negative solrefs (direct stiffness) are kept."""
  m = copy.copy(model)
  floor = 2 * model.opt.timestep
  for name in SOLREF_FIELDS:
    ref = getattr(m, name)
    ref[:, 0] = np.where((ref[:, 0] > 0) & (ref[:, 0] < floor), floor, ref[:, 0])
  m.opt.timestep = dt
  return m


def endings(out: str, step=None, seed: int = 0, episodes: int = 50, key: int = 0,
            physics: str = "run", integrator: str | None = None,
            timestep: float | None = None) -> dict:
  """{goal name: {"kind": (N,) KINDS indices, "final_distance": (N,), "final_xy": (N, 2),
  "first": (N,) first env step within the radius (-1: never)}} for `seed` at checkpoint `step`
  of run folder `out` under `physics` (PHYSICS; a C model with `integrator`, INTEGRATORS, and
  stepped at `timestep` seconds, if given), and the checkpoint under "checkpoint"."""
  if physics not in PHYSICS:
    raise ValueError(f"--physics {physics}: allowed: {', '.join(PHYSICS)}")
  if integrator is not None and (physics == "run" or integrator not in INTEGRATORS):
    raise ValueError(f"--integrator {integrator}: allowed: {', '.join(INTEGRATORS)}, with "
                     f"--physics reference or c (the run's MJX env keeps its own)")
  if timestep is not None and (physics == "run" or not timestep > 0):
    raise ValueError(f"--timestep {timestep}: allowed: seconds > 0 dividing the control period, "
                     f"with --physics reference or c (the run's MJX env keeps its own)")
  import jax

  from hirl_jax.run_folder import load_state, read_config

  if read_config(out).get("workers", 1) > 1:  # a workers=N run: seed i is its own run
    out, seed = os.path.join(out, f"seed-{seed}"), 0
  env, trainer, state, ck = load_state(out, step)
  n = jax.tree.leaves(state)[0].shape[0]
  if not 0 <= seed < n:
    raise ValueError(f"--seed {seed}: {out} holds seeds 0..{n - 1}")
  st = jax.tree.map(lambda x: x[seed], state)
  ant = env.task.robot == "ant"

  nq = env._robot_nq  # the robot's qpos; a movable block's slide joints follow it
  record = lambda qpos, dist, g: {"distance": dist, "xy": qpos[:, :2],  # noqa: E731
                                   "quat": qpos[:, 3:7] if ant else qpos[:, :0],
                                   "block": qpos[:, nq:], "subgoal": g}
  import jax.numpy as jnp
  goals = jnp.repeat(env.eval_goals, episodes, 0)  # eval_rollout's starts: its keys, its goals
  starts = jax.jit(jax.vmap(trainer._reset))(
      jax.random.split(jax.random.PRNGKey(key), goals.shape[0]), goals)
  if physics == "run":
    roll = jax.jit(lambda st, k: trainer.eval_rollout(
        st, k, episodes, lambda es, g: record(es.data.qpos, es.info["distance"], g)))
    es, _, _, rec = jax.device_get(roll(st, jax.random.PRNGKey(key)))
    success = es.info["success"]
  else:
    from envs.reference import reference_model
    import mujoco
    model = reference_model(env) if physics == "reference" else copy.copy(env.mj_model)
    if integrator is not None:
      model.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    if timestep is not None:
      skip = round(env.dt / timestep)
      if skip < 1 or abs(skip * timestep - env.dt) > 1e-9 * env.dt:
        raise ValueError(f"--timestep {timestep}: allowed: seconds > 0 dividing the control "
                         f"period, {env.dt} s (e.g. {env.dt / 10:g})")
      model = with_timestep(model, timestep)
    success, rec = rollout_c(env, trainer, st, model, starts, np.asarray(goals), record)
  radius = env.config.success_radius
  result = {"checkpoint": ck, "block_axes": env.task.block_axes,
            "subgoal_limit": np.asarray(trainer.hi_nets.action_max) if trainer.cfg.hierarchical
            else None}
  c = trainer.cfg.c
  # where the ant was when each segment's subgoal was proposed: (segments, N, 2)
  proposed_at = np.concatenate([np.asarray(starts.data.qpos)[None, :, :2],
                                rec["xy"][c - 1:-1:c]])
  for i, name in enumerate(env.eval_goal_names):
    sl = slice(i * episodes, (i + 1) * episodes)
    dist = rec["distance"][:, sl]
    up = torso_up(rec["quat"][-1, sl]) if ant else None
    within = dist < radius
    result[name] = {"kind": classify(success[sl], dist, up, radius),
                    "final_distance": dist[-1], "final_xy": rec["xy"][-1, sl],
                    "first": np.where(within.any(0), within.argmax(0) + 1, -1),
                    "block": rec["block"][-1, sl],  # the block's final slide, per axis
                    # each segment's proposal at its first step: (segments, N, subgoal size)
                    "subgoals": rec["subgoal"][::c, sl], "proposed_at": proposed_at[:, sl]}
  return result


def report(res: dict, show_xy: bool = False) -> str:
  lines = []
  for name, r in res.items():
    if name in ("checkpoint", "block_axes", "subgoal_limit"):
      continue
    kind, n = r["kind"], len(r["kind"])
    first = r["first"][kind == 0]
    lines.append(f"goal ({name}): success {np.mean(kind == 0):.2f} of {n} episodes; successes "
                 f"first within the radius at env step {np.median(first):.0f} (median)"
                 if first.size else f"goal ({name}): success 0.00 of {n} episodes")
    for k, label in enumerate(KINDS):
      m = kind == k
      if m.any():
        xy = r["final_xy"][m].mean(0)
        lines.append(f"  {label:14s} {m.sum():4d}  final distance {np.median(r['final_distance'][m]):5.1f}"
                     f" (median)  final (x, y) ({xy[0]:5.1f}, {xy[1]:5.1f}) (mean)")
    if show_xy and (kind != 0).any():
      lines.append("  failed episodes end at " + " ".join(
          f"({x:.1f}, {y:.1f})" for x, y in r["final_xy"][kind != 0]))
    if res["block_axes"]:
      lines.append(block_line(r["block"], res["block_axes"]))
    if res["subgoal_limit"] is not None:
      lines += subgoal_lines(r["subgoals"], r["proposed_at"], res["subgoal_limit"])
  return "\n".join(lines)


def block_line(slide, axes: str) -> str:
  """The movable block's final slide from its start (N, axes), over the episodes."""
  moved = (np.abs(slide) > 1.0).any(1)
  mean = ", ".join(f"{ax} {v:+.2f}" for ax, v in zip(axes, slide.mean(0)))
  return (f"  block          moved more than 1 in {moved.sum()} of {len(moved)} episodes; final "
          f"slide (mean) {mean}")


def subgoal_lines(g, at, limit) -> list[str]:
  """The high level's proposals g (segments, N, size): their size in x, y against the limit,
  how often a component sits at its limit, and ant + subgoal in x, y (HIRO's relative subgoal's
  target; HAC's subgoals are absolute) for the first, middle and last segments."""
  xy, lim = g[..., :2], np.asarray(limit)
  at_limit = np.mean(np.abs(g) >= 0.99 * lim)
  target = at + xy
  picks = {"first": 0, "middle": len(g) // 2, "last": len(g) - 1}
  return [f"  subgoals       |(x, y)| {np.median(np.linalg.norm(xy, axis=-1)):.1f} (median) of "
          f"limit {np.linalg.norm(lim[:2]):.1f}; {at_limit:.0%} of components at a limit",
          "  ant + subgoal  " + ", ".join(
              f"{k} segment ({target[i, :, 0].mean():5.1f}, {target[i, :, 1].mean():5.1f})"
              for k, i in picks.items()) + " (mean)"]


def main(argv):
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("out")
  p.add_argument("--step", type=int, default=None, help="checkpoint index (default: the last)")
  p.add_argument("--seed", type=int, default=0)
  p.add_argument("--episodes", type=int, default=50, help="per eval goal")
  p.add_argument("--key", type=int, default=0)
  p.add_argument("--xy", action="store_true", help="list the failed episodes' final (x, y)")
  p.add_argument("--physics", default="run", choices=PHYSICS,
                 help="run: the run's MJX env; reference: MuJoCo C, the reference's physics; c: MuJoCo C, "
                      "the run's model")
  p.add_argument("--integrator", default=None, help="Euler or RK4: the C model's integrator "
                 "(default: the model's own)")
  p.add_argument("--timestep", type=float, default=None, help="seconds per C physics step, a "
                 "divisor of the control period (default: the model's own)")
  a = p.parse_args(argv)
  if a.episodes < 1:
    p.error(f"--episodes {a.episodes}: allowed: an int >= 1")
  try:
    res = endings(a.out, a.step, a.seed, a.episodes, a.key, a.physics, a.integrator,
                  a.timestep)
  except ValueError as e:
    print(f"endings.py: {e}", file=sys.stderr)
    return 2
  print(f"{a.out}, checkpoint {res['checkpoint']}, seed {a.seed}, {a.episodes} episodes per goal, "
        f"key {a.key}, physics {a.physics}"
        + (f" with {a.integrator}" if a.integrator else "")
        + (f" at {a.timestep:g} s" if a.timestep else ""))
  print(report(res, a.xy))
  return 0


if __name__ == "__main__":
  sys.exit(main(sys.argv[1:]))
