# @package _global_
# Two-level HAC (docs/tasks.md §4): hindsight action and goal transitions, subgoal testing with penalty
# -H, critics bounded to [-H, 0], no target networks. Subgoals are positions (x, y; z on Fall).
# As in HAC's reference (critic.py): the squared TD error (the Huber loss starves the bounded
# critic's sigmoid of gradient, which saturated HAC's high critic: docs/results/point/README.md)
# and the optimistic initialisation train.hac_q_init (config.yaml).
algo: hac
train: {goal_space: xy, critic_loss: mse}  # as hirl_jax.algos.Hac.config_defaults
