# @package _global_
# HIRO without the off-policy correction (the paper's ablation).
algo: hiro_norelabel
