"""The runner's schedules (experiments/configs/schedule/): the fast CPU schedule still learns."""


import jax
import numpy as np

from experiments import run  # noqa: E402


def test_fast_schedule_learns_pointmaze():
  """HIRO with schedule=fast (2-D subgoals, 128-128 networks, the low level's actor learning
  rate 3e-4, 4 envs in lockstep, one segment per iteration, 4 random correction candidates) on
  the point U-maze, built by the runner from its configs: success >= 0.8 on (16, 16), around the
  first corner, in at least 3 of the last 5 evaluations of a 24k-step run, after none at the
  first evaluation (with the actor learning rate at 1e-4, seeds 0 and 1 first got there at 12k
  and 8k steps; seed 0 passes at 3e-4 too).

  This is also HIRO's learning test: on the point maze both goal spaces are x, y, so this run
  differs from the README's point-maze config only in its 24k steps, the paper's updates per env
  step (the config has half), one segment per iteration, the actor learning rate and the
  correction's candidates. (The README config's own test, 48k steps at half the updates, cost
  254 s of CI for the same check.)"""
  cfg = run.compose(["env=pointmaze", "algo=hiro", "schedule=fast", "steps=24000",
                     "eval_every=4000", "eval_episodes=10"])
  env, trainer, hyper, _ = run.build(cfg)
  assert (trainer.cfg.num_envs, trainer.cfg.segments_per_iter, trainer.cfg.update_ratio,
          trainer.algo.correction_random) == (4, 1, 1.0, 4)
  _, m = jax.jit(trainer.train)(jax.random.PRNGKey(0), hyper)
  succ = np.asarray(m["success"])  # (blocks, goals)
  g = env.eval_goal_names.index("16,16")
  assert succ[0, g] == 0.0, succ[:, g]
  assert (succ[-5:, g] >= 0.8).sum() >= 3, succ[:, g]
  for k in ("lo_critic", "lo_actor", "hi_critic", "hi_actor"):
    assert np.isfinite(np.asarray(m[k])).all()
