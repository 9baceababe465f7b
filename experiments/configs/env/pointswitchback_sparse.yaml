# @package _global_
# The switchback with a sparse reward (-1 per step until within 5 of the goal, then 0; not in
# SPEC, docs/deviations.md) and its three eval goals as the training goals, as Push and Fall
# train on their one eval goal: a check task where only exploration finds a goal, so flat
# TD3's one-step Gaussian noise does not reach (32, 0), 32 down a straight corridor, and
# HIRO's subgoals, which its low level learns to follow from its own dense reward, do.
# HIRO's CI-sized learning test and its flat-TD3 control run here
# (tests/test_point_layouts.py; 8-seed figures in docs/results/point/README.md). Training
# settings are pointswitchback.yaml's.
defaults:
  - pointswitchback
  - _self_
env_overrides: {episode_length: 200, reward: sparse, mode: eval}
