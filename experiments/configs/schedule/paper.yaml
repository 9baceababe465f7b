# @package _global_
# The paper's schedule (docs/tasks.md §2): the base config's values, unchanged. This is the default.
