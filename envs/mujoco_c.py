"""MuJoCo C as the physics of a jitted program: `jax.pure_callback` into `mujoco.mj_step`.

It is the reference simulator, and on a CPU it trains the ant tasks faster than MJX
(benchmarks/task_speed.py measures by how much under `schedule=fast`). `physics_step` runs one control
step (`frame_skip` physics steps) of a batch of envs in C, from the state the jitted program
carries: qpos, qvel, the solver's warm start, time and the controls. The model is the one the
env built, so only the simulator differs from MJX's: MuJoCo's own collision functions and its
own Newton solver (the model's `iterations`, `ls_iterations`) in float64, the state rounded to
float32 between control steps, as the program stores it.

A physics step that MuJoCo C finds unstable (its bad-qacc, bad-qvel or bad-qpos warnings) makes
MuJoCo reset the data; here that env's state comes back as NaN instead, which the trainer
counts and restarts from a fresh reset, as it does for a blown-up MJX step.

Under `vmap` (envs, and seeds around them) the callback is called once with the whole batch.
On an accelerator it would copy the state to the host and back at every control step: it is a
CPU backend.
"""

from __future__ import annotations

import jax
import mujoco
import numpy as np

_UNSTABLE = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
             mujoco.mjtWarning.mjWARN_BADQPOS)


class Stepper:
  """Steps `model` `frame_skip` times per call, env by env, in one reused `MjData`."""

  def __init__(self, model: mujoco.MjModel, frame_skip: int):
    self.model, self.frame_skip = model, frame_skip
    self.data = mujoco.MjData(model)

  def __call__(self, qpos, qvel, warmstart, time, ctrl, xfrc):
    """Arrays with any leading batch shape; returns the new (qpos, qvel, warmstart, time).
    `xfrc` is `xfrc_applied`, the external force and torque on each body."""
    lead = qpos.shape[:-1]
    flat = [np.asarray(x, np.float64).reshape((-1,) + x.shape[len(lead):])
            for x in (qpos, qvel, warmstart, time, ctrl, xfrc)]
    out = [np.empty_like(x) for x in flat[:4]]
    m, d = self.model, self.data
    for i in range(flat[0].shape[0]):
      d.qpos[:], d.qvel[:], d.qacc_warmstart[:] = flat[0][i], flat[1][i], flat[2][i]
      d.time, d.ctrl[:], d.xfrc_applied[:] = flat[3][i], flat[4][i], flat[5][i]
      for w in _UNSTABLE:
        d.warning[w].number = 0
      for _ in range(self.frame_skip):
        mujoco.mj_step(m, d)
      unstable = any(d.warning[w].number for w in _UNSTABLE)
      for k, x in enumerate((d.qpos, d.qvel, d.qacc_warmstart)):
        out[k][i] = np.nan if unstable else x
      out[3][i] = d.time
    return tuple(o.reshape(lead + o.shape[1:]).astype(np.asarray(src).dtype)
                 for o, src in zip(out, (qpos, qvel, warmstart, time)))


def physics_step(stepper: Stepper, data, ctrl: jax.Array):
  """`data` (an `mjx.Data`, one env's, or a batch under `vmap`) after one control step in C:
  its qpos, qvel, qacc_warmstart and time are replaced; its other fields are left as they were
  (nothing the envs read from them after a step: observations, rewards and positions come from
  qpos and qvel). External forces (`xfrc_applied`) act as in MJX."""
  args = (data.qpos, data.qvel, data.qacc_warmstart, data.time, ctrl, data.xfrc_applied)
  shapes = tuple(jax.ShapeDtypeStruct(x.shape, x.dtype) for x in args[:4])
  qpos, qvel, warm, time = jax.pure_callback(stepper, shapes, *args, vmap_method="broadcast_all")
  return data.replace(qpos=qpos, qvel=qvel, qacc_warmstart=warm, time=time, ctrl=ctrl)

