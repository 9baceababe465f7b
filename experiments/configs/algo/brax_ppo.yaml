# @package _global_
# brax's PPO (brax.training.agents.ppo.train, brax 0.14.2) on envs.to_brax(task): a flat
# baseline from the JAX RL ecosystem (experiments/brax_baselines.py). `brax.*` are that
# function's keyword arguments; what the runner sets (budget, evaluation, seed) is not here.
# Where each value comes from: "brax" = brax's training notebook's ant example; "CPU" = sized
# for this 2-core CPU; "task" = this project's tasks (docs/deviations.md, "brax baselines").
algo: brax_ppo
brax:
  learning_rate: 3.0e-4  # brax
  entropy_cost: 1.0e-2  # brax
  discounting: 0.97  # brax
  unroll_length: 5  # brax
  num_minibatches: 32  # brax
  num_updates_per_batch: 4  # brax
  normalize_observations: true  # brax
  num_envs: 64  # CPU (brax: 4096)
  batch_size: 64  # CPU (brax: 2048); batch_size x num_minibatches must be a multiple of num_envs
  reward_scaling: 0.1  # task: the reward is -||xy - goal||, about -10 a step (brax: 10 for ant's
                       # reward of about +1 a step)
