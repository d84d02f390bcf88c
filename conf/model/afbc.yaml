# Advantage-filtered BC: policy MLP plus a critic Q(s,.) of width critic_width, exp filter.
name: afbc
hidden: [512, 256]
critic_width: 256
filter: exp
beta: 1.0
w_max: 20.0
normalize_advantage: false  # true filters on A / std(A); measured harmful with the SARSA critic (docs/results.md)
target_update: 0.005
critic_lr: 0.0003
