# @package _global_
# Flat TD3 on the task's observation and goal (the paper's flat baseline).
algo: td3
