# @package _global_
# Two-level HAC (SPEC §4): hindsight action and goal transitions, subgoal testing with penalty
# -H, critics bounded to [-H, 0], no target networks. Subgoals are positions (x, y; z on Fall).
algo: hac
train: {relabel: false, goal_space: xy}
