# @package _global_
# HIRO (SPEC §2): two-level TD3 with the off-policy goal correction.
algo: hiro
