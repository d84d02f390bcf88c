# @package _global_
# The best scripted-data setting measured (validation seed 777, docs/results.md "More scripted
# data"): the default skill mixture on the recordings' 6-obstacle maps, 600 games instead of 200,
# lidar with the route hint, BC and AFBC-256. BC 98 / 87.5 / 81 and AFBC-256 98 / 88.5 / 76.5 on
# 0 / 1 / 3 obstacles, against 98 / 85.5 / 77 for BC on the default 200 games; about 8 minutes on
# 2 cores. On the evaluation seed it is no better than the default (BC 97.5 / 90.5 / 74 against
# 98 / 92 / 72). The expert alone (no pauses or wrong moves) was no better than the mixture. All
# measured before the pull flags (repr.pull_safety) were lidar's default; it now runs with them.
experiment_name: beat_baseline
collect:
  name: scripted-600
  games: 600
pipeline:
  models: [bc, afbc-256]
  evaluate_agents: [baseline, oracle]
