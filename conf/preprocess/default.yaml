val_fraction: 0.2
seed: ${seed}  # the top-level seed=N (0) unless set here
remove_idle: true
