# Import recorded human-human games (format: ../shared/datasets/human-human-smallmap/README.md).
defaults:
  - override /env@_global_.collect_env: recordings  # the recordings were made on these rules (goal radius 12.5)
  - _self_

source: import
name: human-human-smallmap
games: 0  # the first N recorded games (in number order); 0: all of them
seed: 0
obstacle_counts: []
path: ${paths.shared}/datasets/human-human-smallmap/raw  # paths.shared=DIR points at another copy
skills: []
