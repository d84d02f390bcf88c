# @package _global_
# The most the default learning gets from data: the scripted expert alone (no pauses or wrong
# moves), 600 games on 0/1/3-obstacle maps of env=paper, 25 epochs. Compare with the default
# mixture of skills (conf/collect/scripted.yaml): README, "Measured results".
experiment_name: beat_baseline
collect:
  name: expert-600
  games: 600
  skills:
    - {name: expert, weight: 1.0, pause_prob: 0.0, pause_len: 0, wrong_move_prob: 0.0}
train:
  epochs: 25
pipeline:
  models: [bc, afbc-256]
  reprs: [lidar]
  evaluate_agents: [baseline, oracle]
