"""A short video of a trained policy from a run's last checkpoint: the maze, the goal (red), the
current subgoal (yellow) and the robot, seen from above.

    python experiments/render.py OUT [--seed 0] [--goal 0] [--every 2] [--size 320]

Writes OUT/policy_<goal>.gif (one noise-free evaluation episode of seed `seed`'s policy).
"""

import argparse
import os
import sys



def main(argv):
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("out")
  p.add_argument("--seed", type=int, default=0)
  p.add_argument("--goal", type=int, default=0, help="index into the task's eval goals")
  p.add_argument("--every", type=int, default=2, help="render every n-th control step")
  p.add_argument("--size", type=int, default=320)
  a = p.parse_args(argv)
  import jax
  import imageio.v3 as iio
  import numpy as np

  from envs.render import top_view
  from hirl_jax import load_policy

  try:
    policy = load_policy(a.out, seed=a.seed)
  except ValueError as e:
    print(f"render.py: {e}", file=sys.stderr)
    return 2
  env = policy.env
  hier = policy.hierarchical

  @jax.jit
  def step(es, carry):
    action, carry = policy.act(carry, es.obs, es.info["goal"])
    return env.step(es, action), carry

  # reset_lazy: reset's start and goal without its mjx.forward (the frames need only qpos)
  es = jax.jit(env.reset_lazy)(jax.random.PRNGKey(a.seed), env.eval_goals[a.goal])
  carry = policy.init()
  frames = []
  z = env.task.floor_z + 0.5
  for t in range(env.config.episode_length):
    es_next, carry = step(es, carry)
    if t % a.every == 0:
      marks = []
      if hier:  # the subgoal's absolute target: robot position + relative goal on x, y
        xy = np.asarray(es.obs[:2]) + np.asarray(carry.subgoal[:2])
        marks.append(((xy[0], xy[1], z), (1.0, 0.85, 0.1, 0.9)))
      frames.append(top_view(env, np.asarray(es_next.data.qpos), size=a.size, marks=marks))
    es = es_next
  name = env.eval_goal_names[a.goal].replace(",", "_")
  path = os.path.join(a.out, f"policy_{name}.gif")
  iio.imwrite(path, np.stack(frames), duration=int(1000 * env.dt * a.every), loop=0)
  print(f"{len(frames)} frames, final distance {float(es.info['distance']):.2f}: {path}")
  return 0


if __name__ == "__main__":
  sys.exit(main(sys.argv[1:]))
