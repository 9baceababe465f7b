# @package _global_
# A point-mass layout that needs a hierarchy (envs/tasks.py): the dense reward leads
# into a wall for its last eval goal. Training settings are the point maze's
# (experiments/configs/env/pointmaze.yaml) with 200-step episodes: the corridor to the last
# goal is 80-104 long and the point moves at most 1 per control step. At 300k steps, 8 seeds
# each, HIRO reached (0, 16) in 5 seeds and flat TD3 in 2 (not significant; neither reached
# (24, 32)): docs/results/point/README.md.
env: pointzigzag
steps: 150000
eval_every: 6000
eval_episodes: 10
env_overrides: {episode_length: 200}
train:
  num_envs: 4
  update_ratio: 0.5
  hidden_lo: [128, 128]
  hidden_hi: [128, 128]
  # HiRL phases at this budget (docs/hirl-defaults.md)
  t_init: 12000
  t_student: 8000
  recent_window: 800  # hirl_norelabel: one phase of high transitions (t_student / c)
hyper:
  lo: {explore_noise: 0.2}
