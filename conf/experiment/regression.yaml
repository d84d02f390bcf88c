# @package _global_
# The reduced but real pipeline behind CI's success-rate floors (tests/regression/).
experiment_name: regression
collect:
  name: scripted-regression  # its own dataset: the default `scripted` (200 games) is another config
  games: 90  # on the default collection's maps (the recordings' 6-obstacle maps)
train:
  epochs: 8
  patience: 0
  progress: false
pipeline:
  models: [bc, afbc-256]
  evaluate_agents: [baseline, oracle, bc+plan]  # bc+plan: BC with lookahead (about 40 s of the run)
evaluate:
  suites: [0, 1]
  games: 100
  seed: 4242
  gifs: 0
