# @package _global_
# The zigzag with a sparse reward (-1 per step until within 5 of the goal, then 0; not in
# SPEC, docs/deviations.md) and its three eval goals as the training goals, as
# pointswitchback_sparse.yaml does for the switchback: a check task where only exploration
# finds a goal. Training settings are pointzigzag.yaml's.
defaults:
  - pointzigzag
  - _self_
env_overrides: {episode_length: 200, reward: sparse, mode: eval}
