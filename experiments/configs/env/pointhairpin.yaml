# @package _global_
# A point-mass layout meant to need a hierarchy (envs/tasks.py): pointswitchback two
# cells wider. Its last eval goal (0, -16) lies 16 behind the start's wall and ~100 along the
# corridor: an optimal flat agent discounting 0.99 per control step stays pressed into the wall,
# an optimal high level discounting 0.99 per subgoal goes round
# (`python experiments/discount_trap.py`). Training settings are pointswitchback's: 200-step
# episodes (the corridor is ~100 long; the point moves at most 1 per control step). HIRO, 8
# seeds, had not touched (0, -16) by 516k steps (docs/results/point/README.md); TD3 not yet run.
env: pointhairpin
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
