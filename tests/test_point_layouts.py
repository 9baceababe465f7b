"""The point-mass layouts that need a hierarchy (issue 15): each builds, resets inside its start
cell, and a scripted point following the corridor's cell centres reaches every eval goal within
an episode, while heading straight for the last goal ends against a wall."""

import collections

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
import quick
import run  # experiments/run.py, on the path from conftest.py
from envs.tasks import CELL, WALL

LAYOUTS = ["pointswitchback", "pointhairpin", "pointzigzag"]
EPISODE = 200


def _cell_of(task, xy):
  ri, rj = task.start_cell
  return int(round(xy[1] / CELL)) + ri, int(round(xy[0] / CELL)) + rj


def _corridor(task, goal):
  """Cell centres from the start cell to the goal's cell through free cells (breadth-first)."""
  start, end = task.start_cell, _cell_of(task, goal)
  prev, todo = {start: None}, collections.deque([start])
  while todo:
    c = todo.popleft()
    for d in ((0, 1), (1, 0), (0, -1), (-1, 0)):
      n = (c[0] + d[0], c[1] + d[1])
      if n not in prev and task.grid[n[0]][n[1]] != WALL:
        prev[n] = c
        todo.append(n)
  assert end in prev, f"{goal} cannot be reached"
  path, c = [], end
  while c is not None:
    path.append(task.cell_center(*c))
    c = prev[c]
  return np.array(path[::-1][1:] + [tuple(goal)], np.float32)


MAX_WAYPOINTS = 16


def _driver(env):
  """A jitted episode of a proportional controller to each waypoint in turn (the next one
  once within 1.0), noise-free. Waypoints are padded with the last to MAX_WAYPOINTS."""
  def drive(goal, wps):
    def body(carry, _):
      s, i = carry
      xy = env.position(s)[:2]
      i = jnp.where((jnp.linalg.norm(wps[i] - xy) < 1.0) & (i < MAX_WAYPOINTS - 1), i + 1, i)
      s = env.step(s, jnp.clip(2.0 * (wps[i] - xy), -1.0, 1.0))
      return (s, i), None
    s0 = env.reset_lazy(jax.random.PRNGKey(0), goal)  # env.reset's qpos, obs and info
    return jax.lax.scan(body, (s0, 0), None, length=EPISODE)[0][0]
  jitted = quick.jit(drive)

  def run(goal, waypoints):
    w = np.concatenate([waypoints, np.repeat(waypoints[-1:], MAX_WAYPOINTS - len(waypoints), 0)])
    return jitted(jnp.asarray(goal, jnp.float32), jnp.asarray(w))
  return run


@pytest.mark.parametrize("name", LAYOUTS)
def test_layout_builds_resets_in_its_start_cell_and_every_goal_is_reachable(name):
  env = envs.make(name, episode_length=EPISODE)
  task = env.task
  assert task.robot == "point" and len(task.eval_goals) == 3
  # reset_lazy: env.reset's qpos and goals without its mjx.forward (test_envs.py checks that)
  states = quick.jit(jax.vmap(env.reset_lazy))(jax.random.split(jax.random.PRNGKey(1), 64))
  xy = np.asarray(states.data.qpos[:, :2])
  assert (np.abs(xy) < CELL / 2 - 1).all()  # inside the start cell, centred at (0, 0)
  goals = np.asarray(states.info["goal"])
  assert (goals >= np.array(task.train_goal_low)).all() and (goals <= task.train_goal_high).all()
  drive = _driver(env)
  for gname, goal in task.eval_goals:
    end = drive(goal, _corridor(task, goal))
    assert bool(end.info["success"]), (name, gname, float(end.info["distance"]))
  # the dense reward's straight line to the last goal runs into a wall and stays short of it
  last = task.eval_goals[-1][1]
  end = drive(last, np.array([last], np.float32))
  assert not bool(end.info["success"]) and float(end.info["distance"]) > 10.0


def test_only_the_hairpin_makes_the_optimal_flat_agent_give_up_its_last_goal():
  """experiments/discount_trap.py's optimal walks (a kinematic point, no learning): on
  pointhairpin's (0, -16) an optimal flat agent (gamma 0.99 per control step) stays at the wall,
  even moving 15 % faster than the point (more than the grid loses off its axes), while an
  optimal high level (gamma 0.99 per subgoal of 10 steps) goes round. On pointswitchback, two
  cells narrower, the flat optimum goes round too, so the check tells the layouts apart."""
  from discount_trap import optimal_walk, start_costs

  hairpin, switchback = envs.tasks.TASKS["pointhairpin"], envs.tasks.TASKS["pointswitchback"]
  goal = hairpin.eval_goals[-1][1]
  assert goal == switchback.eval_goals[-1][1] == (0.0, -16.0)
  flat, high = 0.99, 0.99 ** 0.1
  at_wall = optimal_walk(hairpin, goal, flat, EPISODE, h=0.5, speed=1.15)
  assert 12.0 < at_wall < 13.5  # pressed into the wall below the start: 16 - 4 + radius 0.5
  assert optimal_walk(hairpin, goal, high, EPISODE, h=0.5) < 1.0
  assert optimal_walk(switchback, goal, flat, EPISODE, h=0.5) < 1.0
  # the same from the costs: giving up is optimal on the hairpin, going round costs 0.82x it on
  # the switchback
  best, give_up = start_costs(hairpin, goal, flat, h=0.5)
  assert best == pytest.approx(give_up, rel=1e-6)
  best, give_up = start_costs(switchback, goal, flat, h=0.5)
  assert best < 0.9 * give_up
  # the goals the dense reward leads to: every optimum reaches them
  for _, g in hairpin.eval_goals[:-1]:
    assert optimal_walk(hairpin, g, flat, EPISODE, h=0.5) < 1.0


def test_hiro_reaches_the_switchbacks_first_goal():
  """HIRO as the runner builds it (`env=pointswitchback algo=hiro`: 4 envs, 128-128, half the
  paper's updates per env step, 200-step episodes) on the real MJX layout, 2 seeds vmapped for
  24k steps: at least one seed reaches success >= 0.8 at (32, 0), the first eval goal, four
  cells from the start, and at the first evaluation (4k steps, 1.5k after the warm-up) the
  seeds' mean success there is at most 0.5 (both 0 when written; they first reached 1.0 at 20k
  and 8k). In the committed 600k runs all 12 HIRO seeds got there, 9 of them by 24k
  (docs/results/point/README.md). Flat TD3 gets there as fast: this goal needs no hierarchy;
  (0, -16) does, at a budget no CI test affords (issue 14's control is still missing)."""
  cfg = run.compose(["env=pointswitchback", "algo=hiro", "steps=24000", "eval_every=4000",
                     "eval_episodes=10"])
  env, trainer, hyper, _ = run.build(cfg)
  assert (trainer.cfg.num_envs, trainer.cfg.hidden_hi, env.config.episode_length) == (
      4, (128, 128), EPISODE)
  keys = jax.random.split(jax.random.PRNGKey(0), 2)
  _, m = jax.jit(jax.vmap(trainer.train, in_axes=(0, None)))(keys, hyper)
  succ = np.asarray(m["success"])[:, :, env.eval_goal_names.index("32,0")]  # (seeds, blocks)
  assert succ[:, 0].mean() <= 0.5, succ
  assert succ.max() >= 0.8, succ
  for k in ("lo_critic", "lo_actor", "hi_critic", "hi_actor"):
    assert np.isfinite(np.asarray(m[k])).all()
