"""Typed config schemas, registered in Hydra's ConfigStore so typos and wrong types fail at compose.

Each dataclass is the schema of one config group (``conf/<group>/*.yaml``) or stage section.
``conf/config.yaml`` names the schema ``guidepipe_schema`` in its defaults list, so every yaml file
is validated against these classes. Helpers turn sections into the simulator's frozen params.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, OmegaConf

from guidepipe.errors import GuidepipeError


@dataclass
class RewardConfig:
    goal: float = 1.0
    human_collision: float = -1.0
    robot_collision: float = -0.1
    step: float = -0.01


@dataclass
class EnvConfig:
    name: str = "paper"
    width: float = 400.0
    height: float = 300.0
    radius: float = 5.0
    wall_margin: float = 0.0
    step_size: float = 2.0
    leash: float = 50.0
    max_steps: int = 300
    goal_radius: float = 37.5
    n_obstacles: int = 1
    obstacle_min: float = 30.0
    obstacle_max: float = 100.0
    gamma: float = 0.99
    rewards: RewardConfig = field(default_factory=RewardConfig)


@dataclass
class HumanConfig:
    name: str = "epsilon_follow"
    epsilon: float = 0.12
    follow_steps: int = 3
    taut_margin: float | None = None  # null: env step_size / 4 (DESIGN.md section 3)
    hesitate: float = 0.0
    pull_away: float = 0.0


PLAN_SEARCHES = ("progress", "veto")  # agent.plan.search: how a risky proposal is replaced


@dataclass
class PlanConfig:
    """Lookahead of the ``NAME+plan`` agents (guidepipe.agents.lookahead)."""

    horizon: int = 16  # simulated steps after each proposed move
    rollouts: int = 4  # simulated continuations per move
    tolerance: float = 0.0  # collision rate above which a proposal is replaced (veto: by the safest moves')
    search: str = "progress"  # replace it by route progress (progress) or by collision rate alone (veto)
    hold: int = 5  # progress: each axis move also tried held this many steps (0 or 1: not tried)
    margin: float = 0.0  # progress: moves this many route units from the best may be played (0: the best)
    stall: int = 40  # progress: also search where the human's route progress over this many steps ...
    stall_progress: float = 20.0  # ... is below this many route units (stall=0: search risky moves only)


@dataclass
class AgentConfig:
    """Which agents play in ``evaluate``: names from baseline, oracle, bc, afbc, or checkpoint paths."""

    name: str = "default"
    agents: list[str] = field(
        default_factory=lambda: ["baseline", "oracle", "bc", "afbc-128", "afbc-256", "afbc-512"]
    )
    checkpoints: dict[str, str] = field(default_factory=dict)
    greedy: bool = False
    temperature: float = 0.5  # sampling from pi^(1/T): below 1 sharpens the policy (not used when greedy)
    loop_breaking: bool = False
    pull_shield: bool = False  # learned agents skip robot moves that start an unsafe follow run
    plan: PlanConfig = field(default_factory=PlanConfig)


@dataclass
class SkillConfig:
    """One skill level of the scripted guide; a dataset mixes levels by ``weight``."""

    name: str = "expert"
    weight: float = 1.0
    pause_prob: float = 0.0  # start a reaction pause (both players idle) this step
    pause_len: int = 0  # mean pause length in steps
    wrong_move_prob: float = 0.0  # a random move instead of the planned one
    clearance: float = 8.0  # extra clearance kept from obstacles when planning (smaller: corner cutting)
    carrot_ahead: float = 8.0  # carrot distance beyond the leash length (larger: corner cutting)


# conf/collect/scripted.yaml's mixture (tests/test_configs.py keeps the schema's defaults equal to conf/'s).
SKILL_MIXTURE = (
    SkillConfig("expert", 0.5, 0.006, 8, 0.01, 8.0, 8.0),
    SkillConfig("average", 0.35, 0.01, 10, 0.04, 5.0, 12.0),
    SkillConfig("novice", 0.15, 0.015, 12, 0.08, 2.0, 20.0),
)


@dataclass
class CollectConfig:
    source: str = "scripted"  # scripted | import
    name: str = "scripted"
    games: int = 200
    seed: int = 0
    path: str = ""  # import: folder with map_data_NN.csv / game_data_NN.csv
    # Empty: every game has collect_env.n_obstacles obstacles; else games split evenly over these counts.
    obstacle_counts: list[int] = field(default_factory=list)
    max_steps: int = 1000  # scripted: step limit of a collected game (the recordings run up to 1,140 frames)
    skills: list[SkillConfig] = field(default_factory=lambda: list(SKILL_MIXTURE))


@dataclass
class ReprConfig:
    name: str = "lidar"  # world | egocentric | pixel | lidar
    n_rays: int = 360
    max_range: float = 133.33333333333334  # 400 / 3
    pixel_width: int = 100
    pixel_height: int = 75
    max_obstacles: int = 6
    history: int = 0  # steps of motion history in the features (lidar, world, egocentric; 0: one frame)
    human_clearance: bool = False  # the human's free run along each axis appended (lidar, world, egocentric)
    route: bool = False  # where the map's shortest clear path from the human leads (representations/route.py)
    pull_safety: bool = False  # which leash pulls are safe for the human (representations/pull_safety.py)


@dataclass
class PreprocessConfig:
    val_fraction: float = 0.2
    seed: int = 0
    remove_idle: bool = True


@dataclass
class ModelConfig:
    name: str = "afbc"  # bc | afbc
    hidden: list[int] = field(default_factory=lambda: [512, 256])
    critic_width: int = 256
    filter: str = "exp"  # exp | binary | none
    beta: float = 1.0
    w_max: float = 20.0
    normalize_advantage: bool = False  # filter on A / std(A) over the batch (see algos/losses.py)
    target_update: float = 0.005  # Polyak rate of the critic's target network
    critic_lr: float = 3e-4


@dataclass
class TrainConfig:
    epochs: int = 15
    batch_size: int = 256
    lr: float = 3e-4
    keyframe_weight: float = 1.0  # loss weight of rows where the demonstrator changed its action (1: off)
    ema: float = 0.998  # validate, keep and play a Polyak average of the policy weights (0: the last weights)
    weight_decay: float = 0.0
    patience: int = 8
    seed: int = 0
    device: str = "auto"
    threads: int = (
        0  # torch CPU threads for training; 0: OMP_NUM_THREADS if set, else every core this process may use
    )
    resume: bool = False
    force: bool = False  # retrain even when outputs/checkpoints/<key>/best.pt exists for this config
    max_updates_per_epoch: int = 0  # 0: a full pass over the training set
    augment: bool = True  # mirror samples left-right / top-bottom (lidar), see representations/symmetry.py
    progress: bool = True


@dataclass
class EvaluateConfig:
    suites: list[int] = field(default_factory=lambda: [0, 1, 3])
    games: int = 200
    seed: int = 12345
    gifs: int = 1
    reuse: bool = True  # reuse results of the same agents, checkpoints, env and suites
    workers: int = 0  # processes playing side by side; 0: OMP_NUM_THREADS if set, else every core
    # learned agents play once per checkpoint trained with each of these train.seed values, and
    # each agent's mean over them is reported (guidepipe/evaluation/seeds.py); empty: train.seed's
    train_seeds: list[int] = field(default_factory=list)


@dataclass
class ReportConfig:
    dir: str = "outputs/report"
    results: str = ""  # results.json to report on; empty: the latest evaluate run


@dataclass
class PipelineConfig:
    """What ``guidepipe all`` runs: learned agents by name (bc, afbc-<critic width>) on ``repr``, and
    first the representation comparison on each of ``reprs`` (empty: none)."""

    models: list[str] = field(default_factory=lambda: ["bc", "afbc-128", "afbc-256", "afbc-512"])
    reprs: list[str] = field(default_factory=list)
    evaluate_agents: list[str] = field(default_factory=lambda: ["baseline", "oracle"])


@dataclass
class TrackingConfig:
    enabled: bool = True
    uri: str = "sqlite:///outputs/mlflow.db"
    experiment: str = "guidepipe"


@dataclass
class PathsConfig:
    root: str = "."
    raw: str = "data/raw"
    processed: str = "data/processed"
    outputs: str = "outputs"
    shared: str = "../shared"


@dataclass
class GuidepipeConfig:
    stage: str = MISSING
    seed: int = 0
    debug: bool = False
    experiment_name: str = "default"
    env: EnvConfig = field(default_factory=EnvConfig)
    human: HumanConfig = field(default_factory=HumanConfig)
    agent: AgentConfig = field(default_factory=AgentConfig)
    collect: CollectConfig = field(default_factory=CollectConfig)
    repr: ReprConfig = field(default_factory=ReprConfig)
    preprocess: PreprocessConfig = field(default_factory=PreprocessConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    evaluate: EvaluateConfig = field(default_factory=EvaluateConfig)
    report: ReportConfig = field(default_factory=ReportConfig)
    pipeline: PipelineConfig = field(default_factory=PipelineConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    paths: PathsConfig = field(default_factory=PathsConfig)
    # The env the games of ``collect`` are played on (conf/config.yaml picks env=recordings, the
    # recorded games' rules); ``env`` is for evaluation.
    collect_env: EnvConfig = field(
        default_factory=lambda: EnvConfig(name="recordings", goal_radius=12.5, n_obstacles=6)
    )
    # The human model of the games ``collect`` plays (human@collect_human=...); ``human`` is the one the
    # agents are evaluated against, so ``guidepipe evaluate human=noisy`` tests trained agents on another.
    collect_human: HumanConfig = field(default_factory=HumanConfig)


def register_configs() -> None:
    cs = ConfigStore.instance()
    cs.store(name="guidepipe_schema", node=GuidepipeConfig)
    # ${pid:} in conf/config.yaml's run and sweep dirs: two runs started in the same second get their
    # own dirs. Cached: Hydra copies the launching process's resolved values into each job's config,
    # so a joblib worker resolves the sweep dir the parent run was written to (uncached, it did not)
    if not OmegaConf.has_resolver("pid"):
        OmegaConf.register_new_resolver("pid", lambda: os.getpid(), use_cache=True)
    # ${path:${paths.root},${paths.outputs}}: joined as paths, so an absolute paths.outputs is taken as
    # it is (a "/" between the two made "./" + "/tmp/out" the relative ".//tmp/out")
    if not OmegaConf.has_resolver("path"):
        OmegaConf.register_new_resolver("path", lambda *parts: str(Path(*map(str, parts))))


def env_params(env: EnvConfig, human: HumanConfig):
    """The simulator's frozen params from the ``env`` (or ``collect_env``) and ``human`` sections."""
    from guidepipe.env.params import EnvParams, HumanParams, RewardWeights

    fields = {k: getattr(env, k) for k in EnvParams.__dataclass_fields__ if k not in ("rewards", "human")}
    human_fields = {k: getattr(human, k) for k in HumanParams.__dataclass_fields__}
    return EnvParams(
        **fields,
        rewards=RewardWeights(**{k: getattr(env.rewards, k) for k in RewardWeights.__dataclass_fields__}),
        human=HumanParams(**human_fields),
    )


def no_map_error(section: str, counts_key: str, err: Exception) -> GuidepipeError:
    """The fix for ``section`` (env or collect_env) settings that admit no map: map sampling gave up
    (guidepipe.env.maps.NoSolvableMapError); ``counts_key`` is the setting the obstacle count came from."""
    return GuidepipeError(
        f"{section}: {err}. Make the map larger ({section}.width, {section}.height), the obstacles fewer or "
        f"smaller ({counts_key}, {section}.obstacle_min, {section}.obstacle_max), or the player or goal radius "
        f"smaller ({section}.radius, {section}.goal_radius)."
    )
