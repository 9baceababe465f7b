"""A short video of a trained policy from a run's last checkpoint: the maze, the goal (red), the
current subgoal (yellow) and the robot, seen from above.

    python experiments/render.py OUT [--seed 0] [--goal 0] [--every 2] [--size 320]

Writes OUT/policy_<goal>.gif (one noise-free evaluation episode of seed `seed`'s policy).
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def main(argv):
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("out")
  p.add_argument("--seed", type=int, default=0)
  p.add_argument("--goal", type=int, default=0, help="index into the task's eval goals")
  p.add_argument("--every", type=int, default=2, help="render every n-th control step")
  p.add_argument("--size", type=int, default=320)
  a = p.parse_args(argv)
  import run
  ckpt = os.path.abspath(os.path.join(a.out, "checkpoints"))
  step = run.latest_checkpoint(ckpt)
  if step is None or not os.path.exists(os.path.join(a.out, "config.yaml")):
    print(f"render.py: {a.out} holds no run with a checkpoint", file=sys.stderr)
    return 2
  from omegaconf import OmegaConf
  cfg = OmegaConf.load(os.path.join(a.out, "config.yaml"))
  cfg.resume = False
  env, trainer, hyper, _ = run.build(cfg)

  import imageio.v3 as iio
  import jax
  import jax.numpy as jnp
  import numpy as np
  import orbax.checkpoint as ocp

  from envs.render import top_view
  from hirl_jax import hiro

  keys = jax.random.split(jax.random.PRNGKey(cfg.seed), cfg.seeds)
  abstract = jax.eval_shape(jax.vmap(trainer.init, in_axes=(0, None)), keys, hyper)
  with ocp.CheckpointManager(ckpt) as m:
    state = run.from_checkpoint(m, step, abstract)
  st = jax.tree.map(lambda x: x[a.seed], state)
  hier = trainer.cfg.hierarchical
  c = trainer.cfg.c

  @jax.jit
  def act(es, g, t):
    if hier:
      new = trainer._subgoal(st, jax.tree.map(lambda x: x[None], es), None, False, False)[0][0]
      g = jnp.where(t % c == 0, new, g)
      inp = es.obs
    else:
      inp = jnp.concatenate([es.obs, es.info["goal"]])
    a_ = trainer._low_action(st, inp[None], g[None], None, False, False)[0]
    es2 = env.step(es, a_)
    g2 = hiro.goal_transition(es.obs, g, es2.obs, trainer.dims) if hier else g
    return es2, g2

  es = jax.jit(env.reset)(jax.random.PRNGKey(a.seed), env.eval_goals[a.goal])
  g = jnp.zeros(len(trainer.dims)) if hier else jnp.zeros(0)
  frames = []
  z = env.task.floor_z + 0.5
  for t in range(env.config.episode_length):
    es_next, g_next = act(es, g, jnp.int32(t))
    if t % a.every == 0:
      marks = []
      if hier:  # the subgoal's absolute target: robot position + relative goal on x, y
        xy = np.asarray(es_next.obs[:2]) + np.asarray(g_next[:2])
        marks.append(((xy[0], xy[1], z), (1.0, 0.85, 0.1, 0.9)))
      frames.append(top_view(env, np.asarray(es_next.data.qpos), size=a.size, marks=marks))
    es, g = es_next, g_next
  name = env.eval_goal_names[a.goal].replace(",", "_")
  path = os.path.join(a.out, f"policy_{name}.gif")
  iio.imwrite(path, np.stack(frames), duration=int(1000 * env.dt * a.every), loop=0)
  print(f"{len(frames)} frames, final distance {float(es.info['distance']):.2f}: {path}")
  return 0


if __name__ == "__main__":
  sys.exit(main(sys.argv[1:]))
