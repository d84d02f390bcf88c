# guidepipe all: train these learned agents on repr, then evaluate them beside evaluate_agents
# (baseline and the scripted expert, the ceiling reference). reprs: the representation comparison
# (the models trained and evaluated on each, outputs/experiments/representations.json; empty: none,
# experiment=representations sets world, egocentric, pixel, lidar).
models: [bc, afbc-128, afbc-256, afbc-512]
reprs: []
evaluate_agents: [baseline, oracle]
