# @package _global_
# A schedule for CPU users, chosen by time to success on Ant Maze among the candidates measured
# in docs/schedules.md (each change is a row of docs/deviations.md). It overrides the env's
# training settings. Learning here is bound by gradient steps per second, not by env steps:
# this schedule keeps the paper's updates per env step, each with ~4x fewer matmul FLOPs
# (128-128 against 300-300), and its low level's actor learns at TD3's rate (3e-4), which took
# fewer env steps to each goal.
# Its correction draws 4 random candidates, not 8: 1.15x the env steps/s, and
# a median 400k steps to (16, 0) over 3 seeds against 650k-700k with 8.
eval_episodes: 20  # per eval goal: 50 (the reference) would cost ~15 % of a block at this speed
train:
  goal_space: xy  # efficient-hrl's hiro_xy: 2-D subgoals (3-D with z on Fall)
  hidden_lo: [128, 128]  # both levels' actors and critics; 300-300 in the reference
  hidden_hi: [128, 128]
  num_envs: 4  # envs per seed in lockstep: the per-iteration overhead is shared by 4
  segments_per_iter: 1  # 40 env steps per iteration (eval_every = 50,000 divides)
  update_ratio: 1.0  # the paper's updates per env step
  correction_random: 4  # HIRO's correction: 4 random candidates besides the stored goal and
                        # s_{t+c} - s_t (reference: 8). docs/schedules.md, "Fewer correction candidates"
hyper:
  lo:
    actor_lr: 3.0e-4  # TD3's own (Fujimoto et al.); the reference's 1e-4. Schedule D in docs/schedules.md
