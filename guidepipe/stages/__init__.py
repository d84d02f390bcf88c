"""Pipeline stages. Each module has ``run(cfg, tracker) -> dict``.

Summaries live here, not in the stage modules, so ``guidepipe --help`` imports nothing heavy.
"""

SUMMARIES = {
    "collect": "play two-player games (scripted guide vs human model) or import recorded ones -> data/raw/<name>/",
    "preprocess": "remove idle frames, build world/egocentric/pixel/lidar features, split -> data/processed/",
    "train": "train BC or AFBC on a processed dataset; MLflow run, best.pt/last.pt checkpoints",
    "evaluate": "play every agent on the same suites of games; success rates with 95% Wilson intervals",
    "report": "the paper's Table 1 beside ours, training curves, GIFs -> outputs/report/",
    "all": "the whole default pipeline: collect, preprocess, train (BC, AFBC x widths), evaluate, report",
}
STAGES = tuple(SUMMARIES)

# The sections a checkpoint is addressed by (guidepipe.stages.checkpoints.TRAIN_SECTIONS, and the seed).
CHECKPOINT_SECTIONS = [
    "model",
    "train",
    "repr",
    "preprocess",
    "collect",
    "collect_env",
    "collect_human",
    "seed",
]
# Config sections shown by `guidepipe STAGE --help`: every one its output depends on, and where it goes.
SECTIONS = {
    "collect": ["collect", "collect_env", "collect_human", "seed", "paths"],
    "preprocess": ["collect", "collect_env", "collect_human", "repr", "preprocess", "seed", "paths"],
    "train": [*CHECKPOINT_SECTIONS, "tracking", "paths"],
    # and the train sections: they pick the checkpoint a learned agent's name (bc, afbc-256) stands for
    "evaluate": ["agent", "env", "human", "evaluate", *CHECKPOINT_SECTIONS, "tracking", "paths"],
    "report": ["report", "tracking", "paths"],
    "all": None,
}
