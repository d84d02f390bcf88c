# @package _global_
# Learn from the recorded human-human games with the guide's turns weighted: the recorded guides walk
# long straight runs, so plain BC learns "keep walking away from the human" and times out. Rows where
# the guide changed its action weigh 10x (train.keyframe_weight). Measured on the validation seed (BC):
# 38 / 33.5 / 26.5 -> 50.5 / 41.5 / 39.5 on 0 / 1 / 3 obstacles (50 / 42.5 / 36 with another training
# seed); 3x no gain, 30x worse. README, "Measured results".
defaults:
  - override /collect: import

experiment_name: recordings
train:
  keyframe_weight: 10.0
