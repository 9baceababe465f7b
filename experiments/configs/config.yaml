# The runner's base config: docs/tasks.md §2 (HIRO) values. `env=`, `algo=` and `schedule=` pick a file
# from env/, algo/ and schedule/, which override what they need (in that order: a schedule
# overrides the env's training settings), then env_algo/<env>_<algo>.yaml where one exists (a
# setting for one algorithm on one layout); any key below can be overridden as path=value.
defaults:
  - _self_
  - env: pointmaze
  - algo: hiro
  - schedule: paper
  - optional env_algo: ${env}_${algo}  # env_algo/<env>_<algo>.yaml, where one exists

env_defaults: 3  # the envs' defaults the run is made with: 3, today's; 2, Maze's contacts by
                 # MJX's solver and collision; 1, Maze also at 0.02 s (a config.yaml without
                 # this key is 1; hirl_jax/run_folder.py LEGACY_ENV_OVERRIDES)
seeds: 1  # seeds run vmapped in one program
seed: 0  # seed i uses PRNGKey(seed) split into `seeds` keys
workers: 1  # processes the seeds run in. 1: every seed vmapped in this one program. N > 1: one
            # process per seed, N at a time, each pinned to its own CPU core with XLA's
            # single-threaded Eigen, results merged into `out` as seeds finish (on a CPU with N
            # cores, faster than the vmap: benchmarks/seed_processes.py). Seed i's stream is the same
            # either way (only_seed)
only_seed: null  # i: run seed i of the `seeds` alone, with its stream from the whole run
                 # (what each of the workers' processes runs)
steps: 1000000  # env steps per seed (rounded up to whole eval blocks)
eval_every: 50000  # env steps per seed between evaluations (docs/tasks.md §1.4: 50,000)
eval_episodes: 50  # noise-free episodes per eval goal (docs/tasks.md §1.4: 50)
out: null  # results folder; default runs/<env>-<algo>
resume: false  # continue the run in `out` from its last checkpoint
checkpoint_every: 1  # evaluations between orbax checkpoints
keep_checkpoints: 2  # newest checkpoints kept
keep_every: null  # also keep every checkpoint whose index is a multiple of this (orbax's
                  # keep_period), e.g. for experiments/merge_probe.py on a run's earlier phases
compile: optimized  # quick: XLA's CPU backend optimisation off, for smoke runs: programs
                   # compile ~30 % faster and run ~2x slower (hirl_jax.train.QUICK_COMPILE)
tune_malloc: true  # keep glibc malloc from unmapping freed blocks, so XLA's per-call intermediates
                  # are not page-faulted in again on every call: the same floats, 1.14-1.25x the
                  # env steps/s at the paper's schedule, 1.01x at fast's (hirl_jax/runtime.py,
                  # benchmarks/malloc_tuning.py, docs/results/bench/malloc_tuning-*); false leaves
                  # glibc's defaults
logger: csv  # metrics.csv is always written; tensorboard (or csv,tensorboard) adds event files
             # in OUT/tensorboard/seed_<i>/ with the same scalars

train:  # hirl_jax.train.TrainConfig (static: fixes shapes and structure)
  num_envs: 1
  warmup_steps: 2500
  c: 10
  batch_size: 100
  buffer_size: 200000
  hidden_lo: [300, 300]
  hidden_hi: [300, 300]
  critic_loss: huber
  goal_space: full
  update_ratio: 1.0
  policy_delay: 2
  segments_per_iter: 2
  correction_random: 8  # the correction's random candidates besides the stored goal and
                        # s_{t+c} - s_t (reference: 8); fewer are cheaper (docs/schedules.md)
  correction_fraction: 1.0  # the share of each high-level batch the correction relabels (the reference:
                            # 1.0); the rest keep their stored goals (docs/schedules.md)
  shared_first_layer: true  # the correction's first layer from per-step and per-candidate parts:
                           # same maths up to rounding (benchmarks/update_parts.py)
  # HiRL (docs/hirl-defaults.md)
  t_init: 200000
  t_student: 100000
  recent_window: 10000
  merge_targets: true
  student_init: fresh  # docs/tasks.md §3: every phase's student is a new random init; teacher: a copy of
                       # the high level (fresh Adam), so the merge averages aligned networks
  # HAC: each bounded critic -H sigmoid(f + offset) reads this at initialisation (f = 0), as
  # in HAC's reference (critic.py: q_init = -0.067); must lie in (-c, 0)
  hac_q_init: -0.067

hyper:  # hirl_jax.train.Hyper (numeric leaves; vmappable)
  high_reward_scale: 0.1
  alpha_pi: 0.5
  alpha_q_max: 1.0
  beta_start: 0.5
  beta_end: 0.1
  p_threshold: 0.5
  hac_threshold: 1.0
  hac_test_prob: 0.3
  her_ratio: 0.5
  lo: {actor_lr: 1.0e-4, critic_lr: 1.0e-3, gamma: 0.99, tau: 0.005, policy_noise: 0.2,
       noise_clip: 0.5, explore_noise: 1.0}
  hi: {actor_lr: 1.0e-4, critic_lr: 1.0e-3, gamma: 0.99, tau: 0.005, policy_noise: 0.2,
       noise_clip: 0.5, explore_noise: 1.0}

env_overrides: {}  # passed to envs.make, e.g. env_overrides.episode_length=100
