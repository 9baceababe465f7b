# @package _global_
# brax's SAC (brax.training.agents.sac.train, brax 0.14.2) on envs.to_brax(task): a flat
# baseline from the JAX RL ecosystem (experiments/brax_baselines.py). `brax.*` are that
# function's keyword arguments; what the runner sets (budget, evaluation, seed) is not here.
# Where each value comes from: "brax" = brax's training notebook, whose SAC examples for
# locomotion are hopper and walker2d (it trains ant with PPO); "CPU" = sized for this 2-core
# CPU; "task" = this project's tasks (docs/deviations.md, "brax baselines").
algo: brax_sac
brax:
  learning_rate: 6.0e-4  # brax
  batch_size: 512  # brax
  normalize_observations: true  # brax
  max_replay_size: 1048576  # brax
  min_replay_size: 8192  # brax
  num_envs: 8  # CPU (brax: 128)
  grad_updates_per_step: 8  # CPU: one update per env step, as TD3 here (brax: 64 per 128 envs)
  discounting: 0.99  # task: HIRO's gamma (brax: 0.997 for hopper's 1000-step episodes)
  reward_scaling: 1.0  # task: the reward is -||xy - goal||, about -10 a step (brax: 30 for
                       # hopper's reward of about +3 a step)
