# @package _global_
# The cheap point-mass U-maze (not in the reference; docs/deviations.md). The point crosses the maze in
# about 50 control steps, so episodes are 100 steps; actions are in [-1, 1], so the low level's
# noises are scaled from the ant's [-30, 30] x sigma 1.0 to 0.2. Four envs per seed and half the
# paper's updates per env step make 150k steps take a few minutes here.
env: pointmaze
steps: 150000
eval_every: 6000
eval_episodes: 10
env_overrides: {episode_length: 100}
train:
  num_envs: 4
  update_ratio: 0.5
  hidden_lo: [128, 128]
  hidden_hi: [128, 128]
  # HiRL phases at this budget (docs/hirl-defaults.md)
  t_init: 12000
  t_student: 8000
  recent_window: 800  # hirl_norelabel: one phase of high transitions (t_student / c), as at the ant's 10,000
hyper:
  lo: {explore_noise: 0.2}
