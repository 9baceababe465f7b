# @package _global_
# The switchback with a sparse reward (-1 per step until within 5 of the goal, then 0; not in
# the reference, docs/deviations.md) and its three eval goals as the training goals, as Push and Fall
# train on their one eval goal: a check task where only exploration finds a goal, so flat
# TD3's one-step Gaussian noise rarely reaches (32, 0), 32 down a straight corridor, and
# HIRO's subgoals, which its low level learns to follow from its own dense reward, often do
# (16 seeds each, 64k: HIRO 8/16, TD3 1/16; HiRL 15/16; all seven algorithms in
# docs/results/point/README.md, "The sparse switchback, all seven algorithms"). HIRO's CI-sized
# learning test and its flat-TD3 control run here (tests/test_point_layouts.py). Training
# settings are pointswitchback.yaml's.
defaults:
  - pointswitchback
  - _self_
steps: 64000  # the budget its results were measured at
eval_every: 4000
env_overrides: {episode_length: 200, reward: sparse, mode: eval}
