# @package _global_
# HiRL without relabeling: the student trains on the newest `train.recent_window` transitions.
algo: hirl_norelabel
