# @package _global_
# HAC on the sparse hairpin: the switchback's high critic learning rate, 1e-4 instead of the
# reference's 1e-3 (pointswitchback_hac.yaml). Its reason, a bounded high critic saturating at
# 1e-3 with inputs larger than the U maze's, holds here more: the hairpin's inputs reach 48
# against the switchback's 40. Chosen by that argument, not tuned on the hairpin.
# hyper.hi.critic_lr=0.001 gives the reference's rate back.
hyper:
  hi: {critic_lr: 0.0001}
