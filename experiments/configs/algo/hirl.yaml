# @package _global_
# HiRL (SPEC §3): HIRO plus a student high level relearned every phase and merged back.
algo: hirl
