# @package _global_
# HiRL without multi-policy interaction ("w/o ex"): only the high level proposes subgoals.
algo: hirl_noex
