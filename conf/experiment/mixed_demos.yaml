# @package _global_
# Scripted data with something for AFBC's filter to filter: half the games by the default expert,
# half by a reckless guide that cuts corners (no clearance, a carrot 30 units ahead, 3% wrong moves).
# The reckless games reach the goal in 73% (expert 87.5%) with twice the human collisions. Measured on
# the validation seed (docs/results.md, "Data with something to filter"): over three training seeds AFBC-256 is
# +1.2 [-1.0, +3.3] points above BC on one obstacle, inside the interval, and BC trained on the expert
# half alone (a perfect filter) is no better than BC on all of it.
experiment_name: mixed_demos
collect:
  name: scripted-mixed
  skills:
    - {name: expert, weight: 0.5, pause_prob: 0.006, pause_len: 8, wrong_move_prob: 0.01, clearance: 8.0, carrot_ahead: 8.0}
    - {name: reckless, weight: 0.5, pause_prob: 0.01, pause_len: 10, wrong_move_prob: 0.03, clearance: 0.0, carrot_ahead: 30.0}
