"""The tasks as data: a grid, goals and a reward rule (docs/tasks.md §1.3-1.4).

One maze builder (`envs.maze`) turns any of these into a MuJoCo model; nothing here knows physics.
"""

from __future__ import annotations

import dataclasses

# Grid tokens: 1 wall, 0 free, r start, -1 chasm, B movable block.
WALL, FREE, START, CHASM, BLOCK = "1", "0", "r", "-1", "B"

CELL = 8.0  # maze scaling: a cell is 8 x 8
WALL_HEIGHT = 4.0  # maze height 0.5 x scaling 8


@dataclasses.dataclass(frozen=True)
class Task:
  """A maze task. Coordinates are world coordinates with the start cell centred at (0, 0)."""

  name: str
  robot: str  # "ant" or "point"
  grid: tuple[tuple[str, ...], ...]
  elevated: bool = False  # Fall: every non-chasm cell sits on a platform of height 4
  block_axes: str = ""  # axes a B block slides along: "xy" (Push) or "yz" (Fall)
  goal_dims: int = 2  # 2: reward on xy; 3: reward on xyz (Fall)
  train_goal_low: tuple[float, ...] | None = None  # uniform training goals ...
  train_goal_high: tuple[float, ...] | None = None
  train_goal: tuple[float, ...] | None = None  # ... or one fixed training goal
  eval_goals: tuple[tuple[str, tuple[float, ...]], ...] = ()

  def cells(self, token: str) -> list[tuple[int, int]]:
    return [(i, j) for i, row in enumerate(self.grid) for j, t in enumerate(row) if t == token]

  @property
  def start_cell(self) -> tuple[int, int]:
    (cell,) = self.cells(START)
    return cell

  def cell_center(self, i: int, j: int) -> tuple[float, float]:
    """Centre of cell (row i, column j): (8 j - x_r, 8 i - y_r), docs/tasks.md §1.3."""
    ri, rj = self.start_cell
    return (CELL * (j - rj), CELL * (i - ri))

  @property
  def floor_z(self) -> float:
    """Height the robot stands on outside the chasm."""
    return WALL_HEIGHT if self.elevated else 0.0

  @property
  def eval_goal_names(self) -> tuple[str, ...]:
    return tuple(n for n, _ in self.eval_goals)

  def with_multi_goals(self, low: tuple[float, ...], high: tuple[float, ...]) -> Task:
    return dataclasses.replace(self, train_goal=None, train_goal_low=low, train_goal_high=high)


def _grid(text: str) -> tuple[tuple[str, ...], ...]:
  return tuple(tuple(row.split()) for row in text.strip().split("/"))


U_MAZE = _grid("1 1 1 1 1 / 1 r 0 0 1 / 1 1 1 0 1 / 1 0 0 0 1 / 1 1 1 1 1")
PUSH = _grid("1 1 1 1 1 / 1 0 r 1 1 / 1 0 B 0 1 / 1 1 0 1 1 / 1 1 1 1 1")
FALL = _grid("1 1 1 1 / 1 r 0 1 / 1 0 B 1 / 1 -1 -1 1 / 1 0 0 1 / 1 1 1 1")

# Point-mass layouts that need a hierarchy, with the ant's cells of 8. In both, the
# dense reward -||xy - goal|| leads the point into a wall for the last goal: SWITCHBACK's
# (0, -16) lies 16 behind the start's wall, 80 along the corridor; ZIGZAG's (24, 32) takes four
# turns, and its (0, 16) lies behind the wall below the start.
SWITCHBACK = _grid("1 1 1 1 1 1 1 / 1 0 0 0 0 0 1 / 1 1 1 1 1 0 1 / 1 r 0 0 0 0 1 / 1 1 1 1 1 1 1")
# HAIRPIN is SWITCHBACK two cells wider: its (0, -16) lies 16 behind the start's wall and ~100
# along the corridor, far enough that a flat agent discounting 0.99 per control step does better
# pressed into the wall than going round, while a high level discounting 0.99 per subgoal of 10
# steps goes round (an optimal-planning check: experiments/discount_trap.py).
HAIRPIN = _grid("1 1 1 1 1 1 1 1 1 / 1 0 0 0 0 0 0 0 1 / 1 1 1 1 1 1 1 0 1 / "
                "1 r 0 0 0 0 0 0 1 / 1 1 1 1 1 1 1 1 1")
ZIGZAG = _grid("1 1 1 1 1 1 / 1 r 0 0 0 1 / 1 1 1 1 0 1 / 1 0 0 0 0 1 / 1 0 1 1 1 1 / "
               "1 0 0 0 0 1 / 1 1 1 1 1 1")

_MAZE_EVAL = (("16,0", (16.0, 0.0)), ("16,16", (16.0, 16.0)), ("0,16", (0.0, 16.0)))

TASKS: dict[str, Task] = {
    "antmaze": Task(
        "antmaze", "ant", U_MAZE,
        train_goal_low=(-4.0, -4.0), train_goal_high=(20.0, 20.0), eval_goals=_MAZE_EVAL),
    "antpush": Task(
        "antpush", "ant", PUSH, block_axes="xy",
        train_goal=(0.0, 19.0), eval_goals=(("0,19", (0.0, 19.0)),)),
    "antfall": Task(
        "antfall", "ant", FALL, elevated=True, block_axes="yz", goal_dims=3,
        train_goal=(0.0, 27.0, 4.5), eval_goals=(("0,27,4.5", (0.0, 27.0, 4.5)),)),
    "pointmaze": Task(
        "pointmaze", "point", U_MAZE,
        train_goal_low=(-4.0, -4.0), train_goal_high=(20.0, 20.0), eval_goals=_MAZE_EVAL),
    "pointswitchback": Task(
        "pointswitchback", "point", SWITCHBACK,
        train_goal_low=(-4.0, -20.0), train_goal_high=(36.0, 4.0),
        eval_goals=(("32,0", (32.0, 0.0)), ("32,-16", (32.0, -16.0)), ("0,-16", (0.0, -16.0)))),
    "pointhairpin": Task(
        "pointhairpin", "point", HAIRPIN,
        train_goal_low=(-4.0, -20.0), train_goal_high=(52.0, 4.0),
        eval_goals=(("48,0", (48.0, 0.0)), ("48,-16", (48.0, -16.0)), ("0,-16", (0.0, -16.0)))),
    "pointzigzag": Task(
        "pointzigzag", "point", ZIGZAG,
        train_goal_low=(-4.0, -4.0), train_goal_high=(28.0, 36.0),
        eval_goals=(("24,0", (24.0, 0.0)), ("0,16", (0.0, 16.0)), ("24,32", (24.0, 32.0)))),
}

# docs/tasks.md §1.4 "multi" goal variants (config `multi_goal=true`).
MULTI_GOALS: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "antpush": ((-16.0, -4.0), (16.0, 20.0)),
    "antfall": ((-4.0, -4.0, 0.0), (12.0, 28.0, 5.0)),
}
