# @package _global_
# SPEC §1 task with SPEC §2 training settings (the base config).
env: antpush
steps: 4000000
