# @package _global_
# HiRL (docs/tasks.md §3): HIRO plus a student high level relearned every phase and merged back.
algo: hirl
