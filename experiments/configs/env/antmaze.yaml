# @package _global_
# SPEC §1 task with SPEC §2 training settings (the base config).
env: antmaze
steps: 4000000
