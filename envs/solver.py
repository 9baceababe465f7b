"""A constraint solver for small MJX models: Newton's method with an exact line search.

MJX's own Newton solver (`mujoco.mjx._src.solver.solve`) runs a `while_loop` of Newton steps,
each with a zoom line search of `ls_iterations` steps in a `scan` of `lax.cond`s. Under `vmap`
every env runs every iteration of both loops, and on the block tasks' stiff contacts
(solimp 0.995) a truncated line search needs 8 Newton steps to stop a standing ant from being
thrown up (docs/deviations.md).

This solver minimises the same convex cost (MuJoCo's primal: Gauss term plus the quadratic
penalty of the active pyramidal-cone rows) with Newton steps and no inner loop:
- the Newton direction comes from the Hessian M + J' diag(D active) J (a Cholesky solve);
- the line search is exact. Along the direction the cost is a convex piecewise quadratic whose
  pieces change where a row crosses zero. Its derivative is evaluated at every such breakpoint
  at once (an nefc x nefc array), the bracket around the zero is read off, and the minimiser of
  that piece is solved in closed form.
- it stops when a step leaves the active set unchanged: that step minimised the quadratic the
  Hessian was built for, which then is the cost near the solution, so the solution is exact.

Only what the ant tasks use is supported: the pyramidal cone, no friction loss, a dense mass
matrix. `check_supported` says so for any other model.
"""

from __future__ import annotations

import contextlib
import io

import jax
import jax.numpy as jnp
import mujoco

with contextlib.redirect_stdout(io.StringIO()):  # mjx prints that the optional warp backend is absent
  from mujoco import mjx
  from mujoco.mjx._src import forward, sensor, support


def check_supported(m: mujoco.MjModel) -> None:
  """Raises if `m` uses a feature `newton_solve` does not implement."""
  problems = []
  if m.opt.cone != mujoco.mjtCone.mjCONE_PYRAMIDAL:
    problems.append(f"opt.cone={m.opt.cone} (only the pyramidal cone)")
  if m.dof_frictionloss.any() or m.tendon_frictionloss.any():
    problems.append("friction loss")
  if m.nv >= 60:
    problems.append(f"nv={m.nv} (MJX stores M sparse from nv 60)")
  if m.opt.integrator != mujoco.mjtIntegrator.mjINT_EULER:
    problems.append(f"opt.integrator={m.opt.integrator} (only Euler)")
  if problems:
    raise ValueError("solver='newton_exact' does not support: " + "; ".join(problems))


def _line_search(jaref, jv, d_efc, always, g1, g2):
  """The exact minimiser along the search direction of the piecewise quadratic cost.

  Row i adds 0.5 D_i (jaref_i + a jv_i)^2 while that is active (negative, or always-active);
  the Gauss term adds g1 a + 0.5 g2 a^2. g1 < 0 (a descent direction), so the minimiser is > 0.
  """
  brk = jnp.where(~always & (jv != 0), -jaref / jnp.where(jv == 0, 1.0, jv), -1.0)
  brk = jnp.where(brk > 0, brk, jnp.inf)  # only breakpoints ahead matter
  finite = jnp.isfinite(brk)
  at = jnp.where(finite, brk, 0.0)
  # act[j, i]: row i active at breakpoint j. The slope there is linear in the row terms.
  act = (always[None, :] | (jaref[None, :] + at[:, None] * jv[None, :] < 0)).astype(jv.dtype)
  slope = g1 + at * g2 + act @ (d_efc * jaref * jv) + at * (act @ (d_efc * jv * jv))
  lo = jnp.max(jnp.where(finite & (slope <= 0), brk, 0.0))
  hi = jnp.min(jnp.where(finite & (slope > 0), brk, jnp.inf))
  mid = jnp.where(jnp.isfinite(hi), 0.5 * (lo + hi), lo + 1.0)
  act = always | (jaref + mid * jv < 0)  # the piece the minimiser lies on
  num = g1 + jnp.sum(jnp.where(act, d_efc * jaref * jv, 0.0))
  den = g2 + jnp.sum(jnp.where(act, d_efc * jv * jv, 0.0))
  return jnp.clip(-num / jnp.maximum(den, mujoco.mjMINVAL), lo, hi)


def newton_solve(m: mjx.Model, d: mjx.Data, iterations: int) -> mjx.Data:
  """Newton steps until the active set stops changing (the last step was then exact), at most
  `iterations`; sets qacc, qfrc_constraint and efc_force as MJX's solver does."""
  impl = d._impl
  jac, d_efc, aref = impl.efc_J, impl.efc_D, impl.efc_aref
  mass = support.full_m(m, d)
  always = jnp.arange(jac.shape[0]) < impl.ne + impl.nf
  qacc_smooth, qfrc_smooth = d.qacc_smooth, d.qfrc_smooth
  active = lambda jaref: always | (jaref < 0)

  def cost(qacc):
    jaref = jac @ qacc - aref
    dq = qacc - qacc_smooth
    return 0.5 * dq @ (mass @ dq) + 0.5 * jnp.sum(jnp.where(active(jaref), d_efc * jaref**2, 0.0))

  def body(carry):  # jaref = J qacc - aref and resid = M (qacc - qacc_smooth) move with qacc
    qacc, jaref, resid, act, _, it = carry
    dact = jnp.where(act, d_efc, 0.0)
    grad = resid + jac.T @ (dact * jaref)
    hess = mass + (jac.T * dact) @ jac
    search = -jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(hess), grad)
    jv, mv = jac @ search, mass @ search
    alpha = _line_search(jaref, jv, d_efc, always, search @ resid, search @ mv)
    jaref = jaref + alpha * jv
    new_act = active(jaref)
    return (qacc + alpha * search, jaref, resid + alpha * mv, new_act, jnp.all(new_act == act),
            it + 1)

  qacc = qacc_smooth
  if not m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_WARMSTART:
    qacc = jnp.where(cost(d.qacc_warmstart) < cost(qacc_smooth), d.qacc_warmstart, qacc_smooth)
  jaref = jac @ qacc - aref
  init = (qacc, jaref, mass @ qacc - qfrc_smooth, active(jaref), jnp.array(False), jnp.array(0))
  qacc, jaref, _, act, _, _ = jax.lax.while_loop(
      lambda c: ~c[4] & (c[5] < iterations), body, init)

  efc_force = -jnp.where(act, d_efc, 0.0) * jaref
  return d.tree_replace({"qacc": qacc, "qfrc_constraint": jac.T @ efc_force,
                         "_impl.efc_force": efc_force})


def step(m: mjx.Model, d: mjx.Data, iterations: int) -> mjx.Data:
  """`mjx.step` (Euler) with `newton_solve` in place of MJX's solver."""
  d = forward.fwd_position(m, d)
  d = sensor.sensor_pos(m, d)
  d = forward.fwd_velocity(m, d)
  d = sensor.sensor_vel(m, d)
  d = forward.fwd_actuation(m, d)
  d = forward.fwd_acceleration(m, d)
  if d._impl.efc_J.size == 0:
    d = d.replace(qacc=d.qacc_smooth)
  else:
    d = newton_solve(m, d, iterations)
    d = sensor.sensor_acc(m, d)
  return forward.euler(m, d)
