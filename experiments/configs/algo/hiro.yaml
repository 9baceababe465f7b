# @package _global_
# HIRO (docs/tasks.md §2): two-level TD3 with the off-policy goal correction.
algo: hiro
