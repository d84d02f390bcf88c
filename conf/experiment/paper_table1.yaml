# @package _global_
# The paper's Table 1 setting: lidar, BC and AFBC (critic widths 128/256/512), 200 games on
# 0- and 1-obstacle maps of env=paper. Add collect=import to learn from the recorded games.
# The paper's lidar has no route hint and no pull flags (repr.route=false repr.pull_safety=false);
# `make all` uses both (README).
experiment_name: paper_table1
repr:
  name: lidar
  route: false
  pull_safety: false
pipeline:
  models: [bc, afbc-128, afbc-256, afbc-512]
  evaluate_agents: [baseline, oracle]
evaluate:
  suites: [0, 1]
  games: 200
