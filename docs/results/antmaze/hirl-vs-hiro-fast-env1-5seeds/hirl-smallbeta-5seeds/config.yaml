seeds: 5
workers: 1
only_seed: null
steps: 1500000
eval_every: 50000
eval_episodes: 20
out: hirl-vs-hiro-fast-env1-5seeds/hirl-smallbeta-5seeds
checkpoint_every: 1
keep_checkpoints: 2
compile: optimized
tune_malloc: true
logger: csv
train:
  num_envs: 4
  warmup_steps: 2500
  c: 10
  batch_size: 100
  buffer_size: 200000
  hidden_lo:
  - 128
  - 128
  hidden_hi:
  - 128
  - 128
  critic_loss: huber
  goal_space: xy
  update_ratio: 1.0
  policy_delay: 2
  segments_per_iter: 1
  relabel: true
  correction_random: 4
  correction_fraction: 1.0
  fused_critics: false
  shared_first_layer: true
  t_init: 200000
  t_student: 100000
  multi_policy: true
  recent_window: 10000
  merge_targets: true
  hac_q_init: -0.067
  student_init: fresh
hyper:
  high_reward_scale: 0.1
  alpha_pi: 0.5
  alpha_q_max: 1.0
  beta_start: 0.1
  beta_end: 0.02
  p_threshold: 0.5
  hac_threshold: 1.0
  hac_test_prob: 0.3
  her_ratio: 0.5
  lo:
    actor_lr: 0.0003
    critic_lr: 0.001
    gamma: 0.99
    tau: 0.005
    policy_noise: 0.2
    noise_clip: 0.5
    explore_noise: 1.0
  hi:
    actor_lr: 0.0001
    critic_lr: 0.001
    gamma: 0.99
    tau: 0.005
    policy_noise: 0.2
    noise_clip: 0.5
    explore_noise: 1.0
env_overrides: {}
env: antmaze
algo: hirl
pooled_from:
- out: hirl-smallbeta-fast-env1-2seeds/hirl-smallbeta-seed0
  seed: 0
  seeds:
  - 0
  clock_seeds: 1
- out: hirl-smallbeta-fast-env1-2seeds/hirl-smallbeta-seed1
  seed: 1
  seeds:
  - 1
  clock_seeds: 1
- out: hirl-smallbeta-3seeds-teacher-init-fast-env1/hirl-smallbeta-seed2
  seed: 2
  seeds:
  - 2
  clock_seeds: 1
- out: hirl-smallbeta-fast-env1-4seeds/hirl-smallbeta-seed3
  seed: 3
  seeds:
  - 3
  clock_seeds: 1
- out: hirl-vs-hiro-fast-env1-5seeds/hirl-smallbeta-seed4
  seed: 4
  seeds:
  - 4
  clock_seeds: 1
