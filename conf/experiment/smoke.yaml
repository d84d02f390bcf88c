# @package _global_
# A tiny but real pipeline for tests and CI: few games, few epochs, small suites.
experiment_name: smoke
collect:
  name: scripted-smoke  # its own dataset: the default `scripted` (200 games) is another config
  games: 12
train:
  epochs: 3
  progress: false
pipeline:
  models: [bc, afbc-128]
evaluate:
  suites: [0, 1]
  games: 20
  gifs: 1
