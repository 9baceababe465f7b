# @package _global_
# HAC on pointswitchback (picked by config.yaml's `optional env_algo: ${env}_${algo}`): the high
# level's critic learning rate 1e-4 instead of the reference's 1e-3. At 1e-3 the bounded high
# critic saturates within 6k steps on this layout (inputs up to 40 against the U maze's 16) and
# no seed had a successful episode; at 1e-4 every seed reached the first two goals
# (docs/results/point/README.md, "HAC on pointswitchback"; docs/deviations.md, HAC table).
# hyper.hi.critic_lr=0.001 gives the reference's rate back.
hyper:
  hi: {critic_lr: 0.0001}
