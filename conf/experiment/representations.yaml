# @package _global_
# The paper's representation comparison: BC on world, egocentric, pixel and lidar features,
# validation accuracy and success rates side by side (report section "Representations").
experiment_name: representations
repr:
  route: false  # the paper's representations, without the route hint (the reprs share these keys)
  pull_safety: false  # nor the pull flags
pipeline:
  models: [bc]
  reprs: [world, egocentric, pixel, lidar]
  evaluate_agents: [baseline, oracle]
evaluate:
  suites: [0, 1]
