# Suites are obstacle counts on env (paper by default); every agent plays the same games.
suites: [0, 1, 3]
games: 200
seed: 12345
gifs: 1
reuse: true  # same agents, checkpoints, env and suites: reuse the results (false replays)
workers: 0  # processes playing the agents' suites side by side; 0: OMP_NUM_THREADS if set, else every core (same results at any count)
# Learned agents over several training seeds: each agent plays once per checkpoint trained with
# train.seed=S for S in this list (as bc@seed1, ...), and seed_summary.csv gives each agent's mean
# over them with intervals over games and seeds. [] (default): the checkpoint of train.seed only.
# `guidepipe all` trains every seed; alone: guidepipe train -m model=bc train.seed=0,1,2
train_seeds: []
