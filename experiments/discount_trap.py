"""Which eval goals the dense reward -||xy - goal|| makes an *optimal* discounted agent give up
on: a planning check of the point layouts, no learning involved.

    python experiments/discount_trap.py [--tasks pointmaze,pointswitchback,pointhairpin,pointzigzag]
        [--gamma 0.99] [--c 10] [--steps 200] [--h 0.25]

A goal behind a wall costs a detour that first leads away from it. Staying pressed into the
wall costs d_wall / (1 - gamma) for ever; the detour costs the discounted sum of its distances.
With gamma per control step (flat TD3) a long detour can cost more than the wall, so even a
perfect flat learner stays at the wall. HIRO's high level discounts per subgoal, gamma per c
steps, so its horizon is c times longer and it prefers the detour. (Its reward is
`high_reward_scale` x the c steps' rewards: a scale changes no choice.)

Here the point is an ideal kinematic body: it moves up to 1 unit per control step (the point's
terminal speed, envs/maze.py) anywhere its disc of radius POINT_RADIUS fits between the walls,
and a high level is served by an ideal low level, so its problem is the same walk discounted by
gamma^(1/c) per step. Value iteration on a grid of spacing `h` gives the optimal cost-to-go;
the greedy walk from the start for `steps` steps ends at the optimum's final distance. A goal is
"reached" when that distance is below the env's success radius (5). The real point accelerates
(2 control steps' time constant), so a real detour costs a little more than this one.
"""

from __future__ import annotations

import argparse

import numpy as np


from envs.env import EnvConfig  # noqa: E402
from envs.maze import POINT_RADIUS  # noqa: E402
from envs.tasks import CELL, TASKS, WALL, Task  # noqa: E402


def free_grid(task: Task, h: float):
  """Grid points (xs, ys) over the maze and a mask of those where the point's disc fits."""
  rows, cols = len(task.grid), len(task.grid[0])
  x0, y0 = task.cell_center(0, 0)
  xs = np.arange(x0 - CELL / 2, x0 + CELL * (cols - 0.5) + h / 2, h)
  ys = np.arange(y0 - CELL / 2, y0 + CELL * (rows - 0.5) + h / 2, h)
  px, py = np.meshgrid(xs, ys, indexing="ij")
  free = np.ones(px.shape, bool)
  for i, j in task.cells(WALL):
    cx, cy = task.cell_center(i, j)
    dx = np.maximum(np.abs(px - cx) - CELL / 2, 0.0)
    dy = np.maximum(np.abs(py - cy) - CELL / 2, 0.0)
    free &= np.hypot(dx, dy) > POINT_RADIUS
  return xs, ys, free


def _moves(h: float, speed: float):
  """Grid offsets of one control step: every offset no longer than `speed`."""
  r = int(np.floor(speed / h + 1e-9))
  return [(a, b) for a in range(-r, r + 1) for b in range(-r, r + 1)
          if (a or b) and (a * a + b * b) * h * h <= speed * speed + 1e-9]


def _shift(v, a, b, fill):
  """out[i, j] = v[i + a, j + b], `fill` outside."""
  out = np.full_like(v, fill)
  n, m = v.shape
  out[max(-a, 0):n - max(a, 0), max(-b, 0):m - max(b, 0)] = \
      v[max(a, 0):n - max(-a, 0), max(b, 0):m - max(-b, 0)]
  return out


def _values(task: Task, goal, gamma_step: float, h: float, speed: float, avoid_goal: bool,
            iters: int = 5000, tol: float = 1e-7):
  """Optimal cost-to-go on the grid, cost ||xy - goal|| per step; with `avoid_goal` the goal's
  cell is walled off, which leaves the best walk that never gets there."""
  if task.robot != "point":
    raise ValueError(f"task {task.name!r} has robot {task.robot!r}; this check models the point")
  xs, ys, free = free_grid(task, h)
  px, py = np.meshgrid(xs, ys, indexing="ij")
  d = np.hypot(px - goal[0], py - goal[1])
  if avoid_goal:
    free &= (np.abs(px - goal[0]) > CELL / 2) | (np.abs(py - goal[1]) > CELL / 2)
  big = 1e30
  moves = _moves(h, speed)
  ok = {m: free & _shift(free, *m, False) for m in moves}  # walls are far thicker than a move
  v = np.where(free, d / (1.0 - gamma_step), big)  # staying put for ever: an upper bound
  for _ in range(iters):
    best = v.copy()
    for m in moves:
      best = np.minimum(best, np.where(ok[m], _shift(v, *m, big), big))
    new = np.where(free, d + gamma_step * best, big)
    done = np.max(np.abs(new - v)[free]) < tol * np.max(new[free])
    v = new
    if done:
      break
  else:
    raise RuntimeError(f"value iteration did not converge in {iters} sweeps")
  start = int(np.argmin(np.abs(xs))), int(np.argmin(np.abs(ys)))  # the start, (0, 0)
  return v, d, moves, ok, start


def optimal_walk(task: Task, goal, gamma_step: float, steps: int, h: float = 0.25,
                 speed: float = 1.0) -> float:
  """Final distance to `goal` of the optimal walk from the start (0, 0): `steps` control steps
  of at most `speed` units each, cost ||xy - goal|| per step, discount `gamma_step` per step."""
  v, d, moves, ok, (i, j) = _values(task, goal, gamma_step, h, speed, avoid_goal=False)
  for _ in range(steps):
    i, j = min([(i, j)] + [(i + a, j + b) for a, b in moves if ok[(a, b)][i, j]],
               key=lambda ij: v[ij])
  return float(d[i, j])


def start_costs(task: Task, goal, gamma_step: float, h: float = 0.25,
                speed: float = 1.0) -> tuple[float, float]:
  """(optimal cost-to-go from the start, the best cost-to-go of a walk that never enters the
  goal's cell): where the two are equal, giving up is optimal."""
  out = []
  for avoid in (False, True):
    v, _, _, _, start = _values(task, goal, gamma_step, h, speed, avoid_goal=avoid)
    out.append(float(v[start]))
  return out[0], out[1]


def main():
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--tasks", default="pointmaze,pointswitchback,pointhairpin,pointzigzag")
  p.add_argument("--gamma", type=float, default=0.99, help="per decision (reference: 0.99)")
  p.add_argument("--c", type=int, default=10, help="control steps per subgoal (reference: 10)")
  p.add_argument("--steps", type=int, default=200, help="episode length")
  p.add_argument("--h", type=float, default=0.25, help="grid spacing")
  p.add_argument("--speed", type=float, default=1.0, help="units per control step")
  a = p.parse_args()
  radius = EnvConfig().success_radius
  print(f"optimal walks, {a.steps} steps of <= {a.speed} units, grid {a.h}: final distance "
        f"(reached: < {radius}), and the optimal cost from the start over the best cost of a walk "
        f"that never enters the goal's cell (1.00: giving up is optimal)")
  print(f"{'task':18s} {'goal':>10s} {f'flat (gamma {a.gamma} per step)':>30s} "
        f"{f'high level (gamma {a.gamma} per {a.c} steps)':>38s}")
  for name in a.tasks.split(","):
    if name not in TASKS:
      raise SystemExit(f"--tasks: {name!r} is not a task; allowed: {', '.join(TASKS)}")
    for gname, goal in TASKS[name].eval_goals:
      row = []
      for gamma_step in (a.gamma, a.gamma ** (1.0 / a.c)):
        end = optimal_walk(TASKS[name], goal, gamma_step, a.steps, a.h, a.speed)
        best, give_up = start_costs(TASKS[name], goal, gamma_step, a.h, a.speed)
        row.append(f"{end:.1f} ({'reached' if end < radius else 'gives up'}), "
                   f"{best / give_up:.2f}")
      print(f"{name:18s} {gname:>10s} {row[0]:>30s} {row[1]:>38s}", flush=True)


if __name__ == "__main__":
  main()
