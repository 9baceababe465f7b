"""Top-view pictures of a task with its start and goals marked (MuJoCo's renderer; CPU: osmesa)."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

import mujoco  # noqa: E402
import numpy as np  # noqa: E402


def _marker(scene: mujoco.MjvScene, pos, rgba, size=0.8) -> None:
  if scene.ngeom >= scene.maxgeom:
    return
  mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE,
                      np.array([size, 0, 0]), np.asarray(pos, float), np.eye(3).ravel(),
                      np.asarray(rgba, np.float32))
  scene.ngeom += 1


def top_view(env, qpos=None, size: int = 640, marks=()) -> np.ndarray:
  """RGB image (size, size, 3) from the task's `top` camera; start green, eval goals red.

  `marks` adds (xyz, rgba) spheres, e.g. a subgoal.
  """
  model = env.mj_model
  data = mujoco.MjData(model)
  if qpos is not None:
    data.qpos[:] = qpos
  mujoco.mj_forward(model, data)
  z = env.task.floor_z + 0.3
  with mujoco.Renderer(model, size, size) as r:
    r.update_scene(data, camera="top")
    _marker(r.scene, (0.0, 0.0, z), (0.1, 0.8, 0.2, 0.9))
    for g in np.asarray(env.eval_goals):
      _marker(r.scene, (g[0], g[1], g[2] if len(g) > 2 else z), (0.9, 0.1, 0.1, 0.9))
    for pos, rgba in marks:
      _marker(r.scene, pos, rgba, 0.5)
    return r.render()
