# @package _global_
# The paper's schedule (SPEC §2): the base config's values, unchanged. This is the default.
