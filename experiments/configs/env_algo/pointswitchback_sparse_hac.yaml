# @package _global_
# HAC on the sparse switchback: pointswitchback_hac.yaml's high critic learning rate (1e-4), as
# the layout and its inputs are the switchback's.
defaults:
  - pointswitchback_hac
  - _self_
