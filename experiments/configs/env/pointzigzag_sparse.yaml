# @package _global_
# The zigzag with a sparse reward (-1 per step until within 5 of the goal, then 0; not in
# the reference, docs/deviations.md) and its three eval goals as the training goals, as
# pointswitchback_sparse.yaml does for the switchback: a check task where only exploration
# finds a goal. Not evidence of a hierarchy: 8 seeds each to 64k, HIRO reached (24, 0) in 3,
# flat TD3 in 4, neither the goals behind a turn (docs/results/point/README.md, "The sparse
# zigzag"). Training settings are pointzigzag.yaml's.
defaults:
  - pointzigzag
  - _self_
steps: 64000  # the budget its results were measured at
eval_every: 4000
env_overrides: {episode_length: 200, reward: sparse, mode: eval}
