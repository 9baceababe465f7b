# @package _global_
# The hairpin with a sparse reward (-1 per step until within 5 of the goal, then 0; not in
# the reference, docs/deviations.md) and its three eval goals as the training goals, as
# pointswitchback_sparse.yaml does for the switchback: its nearest goal, (48, 0), lies 48 down
# a straight corridor. 16 seeds each to 128k: HIRO reached it in 6, flat TD3 in none (Fisher
# p = 0.018; docs/results/point/README.md, "The sparse hairpin"). Training settings are
# pointhairpin.yaml's.
defaults:
  - pointhairpin
  - _self_
steps: 128000  # the budget its results were measured at
eval_every: 8000
env_overrides: {episode_length: 200, reward: sparse, mode: eval}
