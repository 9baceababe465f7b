"""One maze builder: a `Task` (grid, goals) plus physics options -> MuJoCo XML.

Two collision layouts share the geometry. `reference` is HIRO's: one box per wall cell and platform
cell, every robot geom colliding with everything through contype/conaffinity. `pairs` is built for
MJX, where every potential contact costs the same whether touching or not: outer walls become
planes, neighbouring wall cells merge, and only explicit robot-vs-world contact pairs are kept.
"""

from __future__ import annotations

import dataclasses
import math

from envs.tasks import BLOCK, CELL, CHASM, WALL, WALL_HEIGHT, Task

# HIRO's ant (docs/tasks.md §1.1): leg direction in the torso frame, ankle axis, ankle range in degrees.
_LEGS = (
    ("front_left", (1, 1), (-1, 1, 0), (30, 70)),
    ("front_right", (-1, 1), (1, 1, 0), (-70, -30)),
    ("back_left", (-1, -1), (-1, 1, 0), (-70, -30)),
    ("back_right", (1, -1), (1, 1, 0), (30, 70)),
)
# Actuator order of HIRO's ant.xml: hip_4, ankle_4, hip_1, ankle_1, hip_2, ankle_2, hip_3, ankle_3.
_ACTUATOR_ORDER = (4, 1, 2, 3)
ANT_GEOMS = ("torso_geom",) + tuple(
    f"{leg}_{part}" for leg, *_ in _LEGS for part in ("aux_geom", "leg_geom", "ankle_geom"))


@dataclasses.dataclass(frozen=True)
class Physics:
  """Physics options of a built model. Defaults are the reference physics."""

  timestep: float = 0.02
  integrator: str = "RK4"  # "RK4" (the reference) or "Euler" (MuJoCo's semi-implicit Euler)
  iterations: int = 100
  ls_iterations: int = 50
  # "mjx": MuJoCo's (MJX's) Newton solver. "newton_exact": envs/solver.py, the same Newton steps
  # with an exact line search, until exact or `iterations` of them (MJX step only; MuJoCo C and
  # the reference always use MuJoCo's own solver).
  solver: str = "mjx"
  # solver="newton_exact" under vmap: once at most 1/solver_compact of the batch is still
  # running, only those envs go on, in a batch that small (1: the whole batch to the slowest).
  # It changes no env's steps, only the work spent on envs already done.
  solver_compact: int = 8
  # "mjx": MJX's collision functions. "closed_form": envs/collision.py's for sphere, capsule and
  # box against world-aligned boxes (MJX step only).
  collision: str = "mjx"
  layout: str = "reference"  # "reference" or "pairs" (see module docstring)
  # With layout="pairs": which ant geoms collide with the floor, walls, platforms and the block.
  # "torso_ankles": the hip and
  # thigh capsules lie inside the convex hull of the torso sphere and the ankle capsules, so
  # against a flat face one of those is always at least as deep (docs/deviations.md). "all":
  # every ant geom, as in the reference.
  wall_geoms: str = "torso_ankles"
  max_contact_points: int = -1  # MJX: keep only the N deepest contacts (-1: all)
  # solref time constant of contacts and joint limits. MuJoCo raises it to 2 x timestep, so at
  # the reference's 0.02 s the 0.02 acts as 0.04: with a smaller timestep, 0.04 keeps the same contacts.
  solref_timeconst: float = 0.02
  eulerdamp: bool = True  # Euler: joint damping implicit (MuJoCo's default) or explicit
  # Which simulator steps the model inside the jitted program: "mjx" (the default), or
  # "mujoco_c", MuJoCo C through a host callback (envs/mujoco_c.py; CPU only), which uses its
  # own collision functions and solver, whatever `solver` and `collision` say.
  backend: str = "mjx"


def _fmt(v) -> str:
  return " ".join(f"{x:g}" for x in v)


@dataclasses.dataclass(frozen=True)
class _Box:
  name: str
  center: tuple[float, float, float]
  half: tuple[float, float, float]


WALL_RGBA, PLATFORM_RGBA = "0.35 0.35 0.45 1", "0.75 0.75 0.72 1"
BOX_MARGIN = 0.02  # the margin MuJoCo gives a contact between two geoms of margin 0.01


def _grow(b: _Box, d: float) -> _Box:
  return dataclasses.replace(b, half=tuple(h + d for h in b.half))


def _merged_rects(cells: set[tuple[int, int]]) -> list[tuple[int, int, int, int]]:
  """Greedy merge of grid cells into rectangles (i0, j0, i1, j1), inclusive, row runs first."""
  runs = []
  for i in sorted({i for i, _ in cells}):
    js = sorted(j for ii, j in cells if ii == i)
    start = prev = js[0]
    for j in js[1:] + [None]:
      if j is not None and j == prev + 1:
        prev = j
        continue
      runs.append((i, start, i, prev))
      if j is not None:
        start = prev = j
  merged: list[list[int]] = []
  for i0, j0, i1, j1 in runs:
    for m in merged:
      if m[1] == j0 and m[3] == j1 and m[2] == i0 - 1:
        m[2] = i1
        break
    else:
      merged.append([i0, j0, i1, j1])
  return [tuple(m) for m in merged]


def _rect_box(task: Task, name: str, rect, z0: float, z1: float, shrink: float = 1.0) -> _Box:
  i0, j0, i1, j1 = rect
  x0, y0 = task.cell_center(i0, j0)
  x1, y1 = task.cell_center(i1, j1)
  return _Box(
      name,
      ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2),
      ((x1 - x0 + CELL) / 2 * shrink, (y1 - y0 + CELL) / 2 * shrink, (z1 - z0) / 2),
  )


def _is_border(task: Task, i: int, j: int) -> bool:
  return i in (0, len(task.grid) - 1) or j in (0, len(task.grid[0]) - 1)


def interior_bounds(task: Task) -> tuple[float, float, float, float]:
  """(xmin, xmax, ymin, ymax) of the area inside the outer ring of wall cells."""
  x0, y0 = task.cell_center(1, 1)
  x1, y1 = task.cell_center(len(task.grid) - 2, len(task.grid[0]) - 2)
  h = CELL / 2
  return (x0 - h, x1 + h, y0 - h, y1 + h)


def _ant_body(z: float) -> str:
  legs = []
  for k, (name, (sx, sy), axis, rng) in enumerate(_LEGS, start=1):
    a, b, c = (0.2 * sx, 0.2 * sy, 0), (0.2 * sx, 0.2 * sy, 0), (0.4 * sx, 0.4 * sy, 0)
    legs.append(f"""
      <body name="{name}_leg">
        <geom name="{name}_aux_geom" type="capsule" size="0.08" fromto="0 0 0 {_fmt(a)}"/>
        <body name="{name}_aux" pos="{_fmt(a)}">
          <joint name="hip_{k}" type="hinge" axis="0 0 1" range="-30 30"/>
          <geom name="{name}_leg_geom" type="capsule" size="0.08" fromto="0 0 0 {_fmt(b)}"/>
          <body name="{name}_foot" pos="{_fmt(b)}">
            <joint name="ankle_{k}" type="hinge" axis="{_fmt(axis)}" range="{_fmt(rng)}"/>
            <geom name="{name}_ankle_geom" type="capsule" size="0.08" fromto="0 0 0 {_fmt(c)}"/>
          </body>
        </body>
      </body>""")
  return f"""
    <body name="torso" pos="0 0 {z:g}">
      <camera name="track" mode="trackcom" pos="0 -3 0.3" xyaxes="1 0 0 0 0 1"/>
      <geom name="torso_geom" type="sphere" size="0.25"/>
      <joint name="root" type="free" armature="0" damping="0" limited="false" margin="0.01"/>
      {"".join(legs)}
    </body>"""


def _ant_actuators() -> str:
  return "".join(
      f'<motor joint="{j}_{k}" ctrllimited="true" ctrlrange="-30 30" gear="1"/>'
      for k in _ACTUATOR_ORDER for j in ("hip", "ankle"))


# Point mass for the cheap `pointmaze`: x/y slides driven by force motors against strong joint
# damping, so the action is close to a velocity command (terminal speed = gear / damping =
# 10 units/s, time constant mass / damping = 0.2 s = 2 control steps).
POINT_RADIUS = 0.5


def _point_body(z: float) -> str:
  return f"""
    <body name="torso" pos="0 0 {z + POINT_RADIUS + 0.1:g}">
      <joint name="slide_x" type="slide" axis="1 0 0" limited="false" armature="0" damping="5"/>
      <joint name="slide_y" type="slide" axis="0 1 0" limited="false" armature="0" damping="5"/>
      <geom name="torso_geom" type="sphere" size="{POINT_RADIUS:g}" mass="1" rgba="0.2 0.4 0.9 1"/>
    </body>"""


def _point_actuators() -> str:
  return ('<motor joint="slide_x" ctrllimited="true" ctrlrange="-1 1" gear="50"/>'
          '<motor joint="slide_y" ctrllimited="true" ctrlrange="-1 1" gear="50"/>')


def robot_geoms(task: Task) -> tuple[str, ...]:
  return ANT_GEOMS if task.robot == "ant" else ("torso_geom",)


def build_xml(task: Task, physics: Physics = Physics()) -> str:
  """MuJoCo XML of `task` with `physics`. Robot first, so its qpos/qvel lead the state vectors."""
  if physics.layout not in ("reference", "pairs"):
    raise ValueError(f"physics.layout={physics.layout!r}; allowed: 'reference', 'pairs'")
  if physics.wall_geoms not in ("all", "torso_ankles"):
    raise ValueError(f"physics.wall_geoms={physics.wall_geoms!r}; allowed: 'all', 'torso_ankles'")
  ref = physics.layout == "reference"
  has_block = bool(task.cells(BLOCK))
  solimp = "0.995 0.995 0.01" if has_block else "0.8 0.8 0.01"
  hz = WALL_HEIGHT / 2  # half height of a wall / platform cell
  off = task.floor_z

  # World geometry --------------------------------------------------------------------------
  walls: list[_Box] = []  # boxes that collide (reference: every cell; pairs: merged inner cells)
  visual: list[_Box] = []  # boxes drawn only
  wall_cells = set(task.cells(WALL))
  if ref:
    walls += [_Box(f"wall_{i}_{j}", (*task.cell_center(i, j), off + hz), (CELL / 2, CELL / 2, hz))
              for i, j in sorted(wall_cells)]
  else:
    inner = {c for c in wall_cells if not _is_border(task, *c)}
    walls += [_rect_box(task, f"wall_{k}", r, off, off + WALL_HEIGHT)
              for k, r in enumerate(_merged_rects(inner))] if inner else []
    visual += [_rect_box(task, f"wallvis_{k}", r, off, off + WALL_HEIGHT)
               for k, r in enumerate(_merged_rects(wall_cells - inner))]
  platforms: list[_Box] = []
  if task.elevated:
    solid = {(i, j) for i, row in enumerate(task.grid) for j, t in enumerate(row) if t != CHASM}
    if ref:
      platforms = [_Box(f"platform_{i}_{j}", (*task.cell_center(i, j), hz), (CELL / 2, CELL / 2, hz))
                   for i, j in sorted(solid)]
    else:
      # Platforms under border walls lie behind the boundary planes: drawn, never touched.
      inner = {c for c in solid if not _is_border(task, *c)}
      platforms = [_rect_box(task, f"platform_{k}", r, 0.0, WALL_HEIGHT)
                   for k, r in enumerate(_merged_rects(inner))]
      visual += [_rect_box(task, f"platformvis_{k}", r, 0.0, WALL_HEIGHT)
                 for k, r in enumerate(_merged_rects(solid - inner))]

  col = 'contype="1" conaffinity="1"' if ref else 'contype="0" conaffinity="0"'
  if not ref:
    # MJX's box collisions (SAT) report only penetrating contacts, while MuJoCo C also makes
    # contacts within the margin (0.01 + 0.01) and pushes them out to it. Growing every box by
    # the margin, with margin 0 on its pairs, gives C's contacts for flat faces.
    walls = [_grow(b, BOX_MARGIN) for b in walls]
    platforms = [_grow(b, BOX_MARGIN) for b in platforms]
  world = [f'<geom name="floor" type="plane" size="40 40 40" material="grid" rgba="1 1 1 1" {col}/>']
  world += [f'<geom name="{b.name}" type="box" pos="{_fmt(b.center)}" size="{_fmt(b.half)}" '
            f'rgba="{WALL_RGBA}" {col}/>' for b in walls]
  world += [f'<geom name="{b.name}" type="box" pos="{_fmt(b.center)}" size="{_fmt(b.half)}" '
            f'rgba="{PLATFORM_RGBA}" {col}/>' for b in platforms]
  world += [f'<geom name="{b.name}" type="box" pos="{_fmt(b.center)}" size="{_fmt(b.half)}" '
            f'rgba="{WALL_RGBA if "wall" in b.name else PLATFORM_RGBA}" contype="0" conaffinity="0"/>'
            for b in visual]
  bounds = interior_bounds(task)
  if not ref:
    xmin, xmax, ymin, ymax = bounds
    for name, pos, zaxis in (("bound_xmin", (xmin, 0, 0), (1, 0, 0)),
                             ("bound_xmax", (xmax, 0, 0), (-1, 0, 0)),
                             ("bound_ymin", (0, ymin, 0), (0, 1, 0)),
                             ("bound_ymax", (0, ymax, 0), (0, -1, 0))):
      world.append(f'<geom name="{name}" type="plane" size="40 40 40" pos="{_fmt(pos)}" '
                   f'zaxis="{_fmt(zaxis)}" contype="0" conaffinity="0" group="3"/>')

  # Movable block --------------------------------------------------------------------------
  block = ""
  block_box = None
  if has_block:
    (bi, bj), = task.cells(BLOCK)
    falling = "z" in task.block_axes
    shrink = 0.99 if falling else 1.0
    bx, by = task.cell_center(bi, bj)
    block_box = _Box("block", (bx, by, off + hz), (CELL / 2 * shrink, CELL / 2 * shrink, hz))
    joints = ""
    for ax in task.block_axes:
      axis = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}[ax]
      rng = (-off, 0.0) if ax == "z" else (-CELL, CELL)
      limited = "true" if falling else "false"
      joints += (f'<joint name="block_{ax}" type="slide" axis="{axis}" armature="0" damping="0" '
                 f'limited="{limited}" range="{_fmt(rng)}" margin="0.01"/>')
    block = f"""
    <body name="block" pos="{_fmt(block_box.center)}">
      {joints}
      <geom name="block" type="box" size="{_fmt(block_box.half)}" mass="{0.001 if falling else 0.0002}"
            rgba="0.9 0.1 0.1 1" {col}/>
      {"" if ref else f'<geom name="block_hull" type="box" size="{_fmt(_grow(block_box, BOX_MARGIN).half)}" '
                      'density="0" contype="0" conaffinity="0" group="3"/>'}
    </body>"""

  # Robot ----------------------------------------------------------------------------------
  if task.robot == "ant":
    robot, actuators = _ant_body(off + 0.75), _ant_actuators()
  else:
    robot, actuators = _point_body(off), _point_actuators()
  robot_col = "" if ref else 'contype="0" conaffinity="0"'

  # Explicit contact pairs (layout="pairs") --------------------------------------------------
  pairs = []
  custom = ""
  if not ref:
    rgeoms = robot_geoms(task)
    wall_side = rgeoms if physics.wall_geoms == "all" else tuple(
        g for g in rgeoms if g == "torso_geom" or g.endswith("ankle_geom"))
    def pair(a, b, grown=False):  # grown: a box grown by BOX_MARGIN takes the margin's place
      pairs.append(f'<pair geom1="{a}" geom2="{b}"' + (' margin="0"/>' if grown else "/>"))
    if task.robot == "ant":  # the point mass slides on the floor without a z dof
      for g in wall_side:
        pair("floor", g)
    for plane in ("bound_xmin", "bound_xmax", "bound_ymin", "bound_ymax"):
      for g in wall_side:
        pair(plane, g)
    for b in walls + platforms:
      for g in wall_side:
        pair(b.name, g, grown=True)
    if block_box is not None:
      for g in wall_side:
        pair("block_hull", g, grown=True)
      pair("floor", "block")  # Fall: the chasm's floor carries the bridge and the ant on it
      if "z" in task.block_axes:
        for b in platforms:
          pair("block", b.name, grown=True)
      else:
        for plane in ("bound_xmin", "bound_xmax", "bound_ymin", "bound_ymax"):
          pair(plane, "block")
        for b in walls:
          pair("block", b.name, grown=True)
    if physics.max_contact_points > 0:
      custom = (f'<custom><numeric name="max_contact_points" '
                f'data="{physics.max_contact_points}"/></custom>')

  xmin, xmax, ymin, ymax = bounds
  tc = physics.solref_timeconst
  return f"""<mujoco model="{task.name}">
  <compiler angle="degree" coordinate="local" inertiafromgeom="true"/>
  <option timestep="{physics.timestep!r}" integrator="{physics.integrator}"
          iterations="{physics.iterations}" ls_iterations="{physics.ls_iterations}">
    <flag eulerdamp="{"enable" if physics.eulerdamp else "disable"}"/>
  </option>
  <size memory="8M"/>
  {custom}
  <default>
    <joint armature="1" damping="1" limited="true" solreflimit="{tc:g} 1"/>
    <geom condim="3" conaffinity="0" margin="0.01" friction="1 0.5 0.5" solref="{tc:g} 1"
          solimp="{solimp}" density="5" rgba="0.8 0.6 0.4 1"/>
    <!-- explicit pairs get exactly what MuJoCo computes for these geoms dynamically -->
    <pair condim="3" margin="0.02" friction="1 1 0.5 0.5 0.5" solref="{tc:g} 1" solimp="{solimp}"/>
  </default>
  <visual>
    <global offwidth="640" offheight="640"/>
    <headlight ambient="0.5 0.5 0.5" diffuse="0.4 0.4 0.4" specular="0 0 0"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.85 0.9 0.85" rgb2="0.75 0.8 0.75"
             width="256" height="256" mark="edge" markrgb="0.6 0.6 0.6"/>
    <material name="grid" texture="grid" texrepeat="10 10"/>
  </asset>
  <worldbody>
    <camera name="top" pos="{(xmin + xmax) / 2:g} {(ymin + ymax) / 2:g} {1.15 * max(xmax - xmin, ymax - ymin) / math.tan(math.radians(22.5)) / 2 + 8:g}" xyaxes="1 0 0 0 1 0" fovy="45"/>
    {"".join(world)}
    {robot.replace('<geom ', f'<geom {robot_col} ') if robot_col else robot}
    {block}
  </worldbody>
  <contact>{"".join(pairs)}</contact>
  <actuator>{actuators}</actuator>
</mujoco>"""
