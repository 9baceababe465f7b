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
- under `vmap` it does not run every env until the slowest is done: once few are still running,
  those are gathered into a small batch and finished there (`_newton`).

Only what the ant tasks use is supported: the pyramidal cone, no friction loss, a dense mass
matrix. `check_supported` says so for any other model.
"""

from __future__ import annotations

import contextlib
import io

import jax
import jax.numpy as jnp
import mujoco
from flax import struct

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


class _Newton(struct.PyTreeNode):
  """The Newton loop's state for one env: jaref = J qacc - aref and resid = M (qacc - qacc_smooth)
  move with qacc; `act` is the active set the next Hessian is built for."""
  qacc: jax.Array
  jaref: jax.Array
  resid: jax.Array
  act: jax.Array
  done: jax.Array  # the last step left the active set unchanged: qacc is exact
  it: jax.Array


class _Problem(struct.PyTreeNode):
  """One env's constraint problem, as `_newton` needs it."""
  jac: jax.Array
  d_efc: jax.Array
  aref: jax.Array
  mass: jax.Array
  always: jax.Array  # rows active whatever their sign (equality, friction loss)
  qacc_smooth: jax.Array
  qfrc_smooth: jax.Array
  qacc0: jax.Array  # the start: the warm start or qacc_smooth, whichever costs less


def _active(p: _Problem, jaref):
  return p.always | (jaref < 0)


def _start(p: _Problem) -> _Newton:
  jaref = p.jac @ p.qacc0 - p.aref
  return _Newton(qacc=p.qacc0, jaref=jaref, resid=p.mass @ p.qacc0 - p.qfrc_smooth,
                 act=_active(p, jaref), done=jnp.array(False), it=jnp.array(0))


def _newton_step(p: _Problem, c: _Newton) -> _Newton:
  dact = jnp.where(c.act, p.d_efc, 0.0)
  grad = c.resid + p.jac.T @ (dact * c.jaref)
  hess = p.mass + (p.jac.T * dact) @ p.jac
  search = -jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(hess), grad)
  jv, mv = p.jac @ search, p.mass @ search
  alpha = _line_search(c.jaref, jv, p.d_efc, p.always, search @ c.resid, search @ mv)
  jaref = c.jaref + alpha * jv
  act = _active(p, jaref)
  return _Newton(qacc=c.qacc + alpha * search, jaref=jaref, resid=c.resid + alpha * mv, act=act,
                 done=jnp.all(act == c.act), it=c.it + 1)


def _newton(p: _Problem, iterations: int, compact: int) -> _Newton:
  """Newton steps from `p.qacc0` until exact, at most `iterations`.

  Under `vmap` a plain `while_loop` runs every env until the slowest is done. On the block
  tasks an env needs 2.7 steps on average and the slowest of 128 needs 8, so the batched rule
  below runs the whole batch only while more than 1/`compact` of it is still running, then
  gathers the envs still running into a batch that small and finishes them there. Each env
  takes the same steps either way; only the work for envs already done is saved.
  """
  running = lambda c: ~c.done & (c.it < iterations)

  @jax.custom_batching.custom_vmap
  def solve(p):
    return jax.lax.while_loop(running, lambda c: _newton_step(p, c), _start(p))

  @solve.def_vmap
  def solve_batched(axis_size, in_batched, p):
    p = jax.tree.map(lambda x, b: x if b else jnp.broadcast_to(x, (axis_size,) + x.shape),
                     p, in_batched[0])
    steps = jax.vmap(_newton_step)
    k = max(1, -(-axis_size // compact))  # the envs the tail runs on

    def masked_steps(p, c):  # a step for the running envs, the others kept as they are
      run = running(c)
      return jax.tree.map(lambda new, old: jnp.where(
          run.reshape(run.shape + (1,) * (new.ndim - 1)), new, old), steps(p, c), c)

    c = jax.lax.while_loop(lambda c: jnp.sum(running(c)) > k, lambda c: masked_steps(p, c),
                           jax.vmap(_start)(p))

    def tail(c):  # the (at most k) envs still running, in a batch of k
      idx = jnp.argsort(~running(c), stable=True)[:k]
      sub_p, sub = jax.tree.map(lambda x: x[idx], (p, c))
      sub = jax.lax.while_loop(lambda s: jnp.any(running(s)), lambda s: masked_steps(sub_p, s),
                               sub)
      return jax.tree.map(lambda x, y: x.at[idx].set(y), c, sub)

    # Each round finishes the k envs it takes, so axis_size rounds always suffice; the bound
    # only keeps a broken round from looping for ever.
    c, _ = jax.lax.while_loop(lambda cr: jnp.any(running(cr[0])) & (cr[1] < axis_size),
                              lambda cr: (tail(cr[0]), cr[1] + 1), (c, jnp.array(0)))
    return c, jax.tree.map(lambda _: True, c)

  return solve(p)


def _problem(m: mjx.Model, d: mjx.Data) -> _Problem:
  impl = d._impl
  jac, d_efc, aref = impl.efc_J, impl.efc_D, impl.efc_aref
  mass = support.full_m(m, d)
  p = _Problem(jac=jac, d_efc=d_efc, aref=aref, mass=mass,
               always=jnp.arange(jac.shape[0]) < impl.ne + impl.nf,
               qacc_smooth=d.qacc_smooth, qfrc_smooth=d.qfrc_smooth, qacc0=d.qacc_smooth)
  if m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_WARMSTART:
    return p

  def cost(qacc):
    jaref = jac @ qacc - aref
    dq = qacc - p.qacc_smooth
    return 0.5 * dq @ (mass @ dq) + 0.5 * jnp.sum(jnp.where(_active(p, jaref),
                                                            d_efc * jaref**2, 0.0))

  return p.replace(qacc0=jnp.where(cost(d.qacc_warmstart) < cost(p.qacc_smooth),
                                   d.qacc_warmstart, p.qacc_smooth))


def newton_solve(m: mjx.Model, d: mjx.Data, iterations: int, compact: int = 8) -> mjx.Data:
  """Newton steps until the active set stops changing (the last step was then exact), at most
  `iterations`; sets qacc, qfrc_constraint and efc_force as MJX's solver does. Under `vmap`,
  once no more than 1/`compact` of the batch is still running, only those envs go on
  (`_newton`); `compact=1` runs the whole batch to the end."""
  p = _problem(m, d)
  c = _newton(p, iterations, compact)
  efc_force = -jnp.where(c.act, p.d_efc, 0.0) * c.jaref
  return d.tree_replace({"qacc": c.qacc, "qfrc_constraint": p.jac.T @ efc_force,
                         "_impl.efc_force": efc_force})


def step(m: mjx.Model, d: mjx.Data, iterations: int, compact: int = 8) -> mjx.Data:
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
    d = newton_solve(m, d, iterations, compact)
    d = sensor.sensor_acc(m, d)
  return forward.euler(m, d)
