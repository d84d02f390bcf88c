# Parallel jobs on this machine through Hydra's joblib launcher (installed with guidepipe):
#   guidepipe train -m hydra/launcher=local train.threads=1 model=afbc model.critic_width=128,256,512
# One process per job; give each job one torch thread (train.threads=1) so jobs do not fight for cores,
# and evaluate jobs one process each (evaluate.workers=1; or OMP_NUM_THREADS=1 for both).
# `hydra/launcher=joblib` works too (the plugin's defaults, n_jobs=-1: one job per core).
defaults:
  - joblib

n_jobs: 2
