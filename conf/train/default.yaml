epochs: 15  # with the averaged weights validation accuracy gains ~0.5 points from 15 to 25 epochs; make all stays under 5 min
batch_size: 256
lr: 0.0003  # 1e-3 made early stopping pick underfit epochs: success varied 62-78% over seeds (docs/results.md)
ema: 0.998  # keep and play an average of the policy weights: validation accuracy jumped 47-70% between epochs without it (docs/results.md)
keyframe_weight: 1.0  # loss weight of the rows where the demonstrator changed its action (1: all rows alike)
weight_decay: 0.0
patience: 8
seed: ${seed}  # the top-level seed=N (0) unless set here
device: auto
threads: 0  # torch threads; 0: OMP_NUM_THREADS if set, else every core (two runs side by side: OMP_NUM_THREADS=1 each)
resume: false
force: false
max_updates_per_epoch: 0
augment: true  # random mirrors of each sample (lidar); the task is mirror-symmetric
progress: true
