"""Closed-form box contacts for the maze models, in place of MJX's general convex ones.

MJX collides a capsule or sphere with a box through its general convex-polytope code, and two
boxes through a separating-axis search over faces and edges. On the block tasks these take about
half of a physics step. The maze's boxes are simpler: the signed distance to a box is closed
form, and the boxes that meet another box (the block, the walls, Fall's platforms) never rotate.

- plane vs box: the four corners of the face that looks at the plane, exact for a plane normal
  along a box axis (`check_supported`).
- sphere vs box: one contact at the sphere centre's signed distance.
- capsule vs box: the signed distance along the capsule's segment is convex, so bisection on
  the sign of its slope finds its deepest (or closest) point; a second contact sits at the segment's far end,
  so that a capsule lying on a face gets two, as in MuJoCo.
- box vs box, both axis-aligned in world (`check_supported`): the contact normal is the axis of
  least overlap, with contacts at the four corners of the overlap of the touching faces.

Each function keeps the number of contacts MJX's own emits (1, 2 and 4), so `mjx.make_data`'s
contact arrays fit. `patched` swaps them into MJX's collision table while a step is traced.
"""

from __future__ import annotations

import contextlib
import io
import itertools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

with contextlib.redirect_stdout(io.StringIO()):  # mjx prints that the optional warp backend is absent
  from mujoco.mjx._src import collision_driver, math
  from mujoco.mjx._src.collision_primitive import collider
  from mujoco.mjx._src.types import GeomType

_BISECTIONS = 10  # the deepest point to 2^-11 of the segment (0.3 mm on an ankle; an edge
# contact's normal then to 0.4 degrees)


def _box_sdf(p, half):
  """Signed distance from box-frame point `p` to the box, and its gradient (outward normal)."""
  q = jnp.abs(p) - half
  outside = jnp.maximum(q, 0.0)
  out_norm = jnp.linalg.norm(outside)
  qmax = jnp.max(q)
  inside = jnp.minimum(qmax, 0.0)
  face = jnp.where(q == qmax, jnp.where(p < 0, -1.0, 1.0), 0.0)  # a tie: an edge's diagonal
  face = face / jnp.linalg.norm(face)
  normal = jnp.where(out_norm > 0, jnp.sign(p) * outside / jnp.maximum(out_norm, 1e-12), face)
  return out_norm + inside, normal


def _point_box(p_world, radius, box):
  """(dist, pos, normal box->point) of a sphere of `radius` at `p_world` against `box`."""
  sd, n = _box_sdf(box.mat.T @ (p_world - box.pos), box.size)
  n = box.mat @ n
  dist = sd - radius
  return dist, p_world - n * (radius + 0.5 * dist), n


@collider(ncon=4)
def plane_box(plane, box):
  """The four corners of the box face that looks at the plane (an axis of the box's frame)."""
  n_world = plane.mat[:, 2]
  n = box.mat.T @ n_world
  k = jnp.argmax(jnp.abs(n))
  axes = jnp.arange(3)
  corners = []
  for c0, c1 in itertools.product((-1.0, 1.0), repeat=2):  # the two axes after k, cyclically
    sign = jnp.where(axes == k, -jnp.sign(n[k]), jnp.where(axes == (k + 1) % 3, c0, c1))
    corners.append(box.pos + box.mat @ (sign * box.size))
  corners = jnp.stack(corners)
  dist = (corners - plane.pos) @ n_world
  frame = math.make_frame(n_world)
  return dist, corners - 0.5 * dist[:, None] * n_world, jnp.stack([frame] * 4)


@collider(ncon=1)
def sphere_box(sphere, box):
  dist, pos, n = _point_box(sphere.pos, sphere.size[0], box)
  return dist, pos, math.make_frame(-n)


@collider(ncon=2)
def capsule_box(cap, box):
  seg = cap.mat[:, 2] * cap.size[1]
  a, b = cap.pos - seg, cap.pos + seg
  a_box, b_box = box.mat.T @ (a - box.pos), box.mat.T @ (b - box.pos)
  step = b_box - a_box

  def bisect(_, lohi):  # sd along the segment is convex: follow the sign of its slope
    lo, hi = lohi
    mid = 0.5 * (lo + hi)
    p = a_box + mid * step
    q = jnp.abs(p) - box.size
    outward = jnp.where(jnp.any(q > 0), p - jnp.clip(p, -box.size, box.size),  # unnormalised
                        jnp.where(q == jnp.max(q), jnp.sign(p), 0.0))  # inside: nearest face
    uphill = outward @ step > 0
    return jnp.where(uphill, lo, mid), jnp.where(uphill, mid, hi)

  lo, hi = jax.lax.fori_loop(0, _BISECTIONS, bisect, (0.0, 1.0), unroll=True)
  t = 0.5 * (lo + hi)
  # The ends are exact where the segment meets a face at an angle, the bisection is not.
  sd = lambda t: _box_sdf(a_box + t * step, box.size)[0]
  t = jnp.where(sd(0.0) <= sd(t), 0.0, jnp.where(sd(1.0) <= sd(t), 1.0, t))
  ends = [a + t * (b - a), jnp.where(t > 0.5, a, b)]
  dist, pos, n = jax.vmap(lambda p: _point_box(p, cap.size[0], box))(jnp.stack(ends))
  return dist, pos, jax.vmap(math.make_frame)(-n)


@collider(ncon=4)
def box_box(b1, b2):
  """Two world-aligned boxes: contacts on the face pair of least overlap."""
  d = b2.pos - b1.pos
  overlap = b1.size + b2.size - jnp.abs(d)
  k = jnp.argmin(overlap)
  sign = jnp.where(d[k] < 0, -1.0, 1.0)
  normal = jnp.where(jnp.arange(3) == k, sign, 0.0)
  sep = jnp.maximum(-overlap, 0.0)
  dist = jnp.where(jnp.all(overlap > 0), -overlap[k], jnp.linalg.norm(sep))
  lo = jnp.maximum(b1.pos - b1.size, b2.pos - b2.size)
  hi = jnp.minimum(b1.pos + b1.size, b2.pos + b2.size)
  mid = 0.5 * (lo + hi)
  lo, hi = jnp.minimum(lo, mid), jnp.maximum(hi, mid)  # separated along an axis: its midpoint
  # the plane halfway between the two touching faces
  plane = 0.5 * ((b1.pos[k] + sign * b1.size[k]) + (b2.pos[k] - sign * b2.size[k]))
  axes = jnp.arange(3)
  corners = []
  for c0, c1 in itertools.product((False, True), repeat=2):  # the two axes after k, cyclically
    pick_hi = jnp.where(axes == (k + 1) % 3, c0, c1)
    corners.append(jnp.where(axes == k, plane, jnp.where(pick_hi, hi, lo)))
  frame = math.make_frame(normal)
  return (jnp.full(4, dist), jnp.stack(corners), jnp.stack([frame] * 4))


FUNCTIONS = {
    (GeomType.PLANE, GeomType.BOX): plane_box,
    (GeomType.SPHERE, GeomType.BOX): sphere_box,
    (GeomType.CAPSULE, GeomType.BOX): capsule_box,
    (GeomType.BOX, GeomType.BOX): box_box,
}


@contextlib.contextmanager
def patched():
  """MJX's collision table with `FUNCTIONS` in it, for the duration of a trace."""
  table = collision_driver._COLLISION_FUNC
  saved = {k: table[k] for k in FUNCTIONS}
  table.update(FUNCTIONS)
  try:
    yield
  finally:
    table.update(saved)


def check_supported(m: mujoco.MjModel) -> None:
  """Raises unless every box is world-aligned and only slides, and every plane faces a world axis."""
  d = mujoco.MjData(m)
  mujoco.mj_forward(m, d)
  for g in np.flatnonzero(m.geom_type == mujoco.mjtGeom.mjGEOM_PLANE):
    normal = d.geom_xmat[g].reshape(3, 3)[:, 2]
    if not np.isclose(np.abs(normal).max(), 1.0, atol=1e-9):
      name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)
      raise ValueError(f"collision='closed_form' needs planes with a world axis as normal; "
                       f"plane {name!r} has normal {normal}")
  boxes = np.flatnonzero(m.geom_type == mujoco.mjtGeom.mjGEOM_BOX)
  for g in boxes:
    body, bad = m.geom_bodyid[g], []
    while body:
      for j in range(m.body_jntadr[body], m.body_jntadr[body] + m.body_jntnum[body]):
        if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_SLIDE:
          bad.append(j)
      body = m.body_parentid[body]
    if bad or not np.allclose(d.geom_xmat[g], np.eye(3).ravel(), atol=1e-9):
      name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)
      raise ValueError(f"collision='closed_form' needs world-aligned boxes that only slide; "
                       f"geom {name!r} can rotate")
