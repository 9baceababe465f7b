# @package _global_
# docs/tasks.md §1 task with docs/tasks.md §2 training settings (the base config).
env: antmaze
steps: 4000000
