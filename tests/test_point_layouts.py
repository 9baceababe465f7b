"""The point-mass layouts that need a hierarchy: each builds, resets inside its start
cell, and a scripted point following the corridor's cell centres reaches every eval goal within
an episode, while heading straight for the last goal ends against a wall."""

import collections

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
import quick
from experiments import run  # experiments/run.py, on the path from conftest.py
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
  from experiments.discount_trap import optimal_walk, start_costs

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


def _runner_success(overrides, goal, seeds=2):
  """The runner's config with `overrides`, `seeds` seeds vmapped from split(PRNGKey(0)):
  success at `goal` (seeds, evaluations), the metrics and the trainer."""
  env, trainer, hyper, _ = run.build(run.compose(overrides))
  keys = jax.random.split(jax.random.PRNGKey(0), seeds)
  _, m = jax.jit(jax.vmap(trainer.train, in_axes=(0, None)))(keys, hyper)
  g = env.eval_goal_names.index(goal)
  return np.asarray(m["success"])[:, :, g], m, trainer


def test_hiro_finds_the_sparse_switchbacks_first_goal_and_flat_td3_does_not():
  """HIRO's CI-sized learning test, with a flat control: a goal where HIRO beats
  flat TD3 under the same budget. `env=pointswitchback_sparse` is the switchback (4 envs,
  128-128, half the paper's updates per env step, 200-step episodes) with the reward -1 until
  within 5 of the goal and the eval goals as training goals, so nothing but exploration finds
  (32, 0), 32 down a straight corridor. HIRO's low level learns to follow subgoals from its own
  dense reward and the high level's subgoals carry the point far; flat TD3's noise is one step
  long. 2 seeds each, vmapped, 24k steps: at least one HIRO seed reaches success >= 0.8 at
  (32, 0) and holds it at the last evaluation, after 0 at the first (4k steps); no TD3 seed
  reaches 0.8 there at any evaluation, while the same TD3 under the dense reward reaches it at
  both seeds by 12k (so a broken TD3 fails the test). When written, HIRO's seed 1 held 1.0 from
  16k and seed 0 stayed at 0; TD3's seeds were 0 at every evaluation (one of seed 1's touched the goal in 4
  of 10 episodes without ending there). Run by run.py with 16 seeds each to 64k, HIRO reached
  (32, 0) in 8/16 seeds and TD3 in 1/16 (Fisher p = 0.015; by 24k 6/16 against 1/16, p = 0.08;
  docs/results/point/README.md, "HIRO against flat TD3 on the sparse switchback"): those runs
  are the evidence, this 2-seed run the check."""
  common = ["env=pointswitchback_sparse", "steps=24000", "eval_every=4000", "eval_episodes=10"]
  hiro, m, trainer = _runner_success(common + ["algo=hiro"], "32,0")
  assert (trainer.cfg.num_envs, trainer.cfg.hidden_hi, trainer.cfg.update_ratio) == (
      4, (128, 128), 0.5)
  assert (hiro[:, 0] == 0.0).all(), hiro
  assert ((hiro.max(1) >= 0.8) & (hiro[:, -1] >= 0.8)).any(), hiro
  for k in ("lo_critic", "lo_actor", "hi_critic", "hi_actor"):
    assert np.isfinite(np.asarray(m[k])).all()
  td3, m, _ = _runner_success(common + ["algo=td3"], "32,0")
  assert (td3 < 0.8).all(), td3
  assert np.isfinite(np.asarray(m["lo_critic"])).all()
  # the control's own control: the same TD3 learns (32, 0) on the same layout under the dense
  # reward, which leads straight down the corridor (when written: 1.0 from 4k at both seeds)
  dense, _, _ = _runner_success(["env=pointswitchback", "steps=12000", "eval_every=4000",
                                 "eval_episodes=10", "algo=td3"], "32,0")
  assert (dense[:, -1] >= 0.8).all(), dense
