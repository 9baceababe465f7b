# @package _global_
# A schedule for CPU users, chosen by time to success on Ant Maze (docs/schedules.md; each
# change is a row of docs/deviations.md). It overrides the env's training settings.
eval_episodes: 20  # per eval goal: 150 episodes of 500 steps would cost ~20 % of a block
train:
  goal_space: xy  # efficient-hrl's hiro_xy: 2-D subgoals (3-D with z on Fall)
  num_envs: 8  # env steps are cheap next to updates here: 8 envs in lockstep
  segments_per_iter: 1  # 80 env steps per iteration, so that eval_every = 50,000 divides
  update_ratio: 0.25  # a quarter of the paper's updates per env step: ~the same updates per second
