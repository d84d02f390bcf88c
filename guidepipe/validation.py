"""Range checks of the composed config: out-of-range values are refused before any work.

The typed schemas (guidepipe/config.py) catch misspelt keys and wrong types; ``check_ranges`` catches
values of the right type that no stage can use (``train.batch_size=0``, ``collect.seed=-1``). The
checks are one declarative table, ``RULES``, of ``guidepipe.rules.Rule``s: a key path, a predicate and
the allowed range in words. Called by ``guidepipe.cli.compose`` on every composed config (each value
of a sweep too); some stages check a few of these values again for callers that bypass the CLI.
"""

from __future__ import annotations

import math
import re
from typing import Any

from omegaconf import DictConfig, OmegaConf

from guidepipe.config import PLAN_SEARCHES, RewardConfig
from guidepipe.errors import ConfigError
from guidepipe.rules import (
    Rule,
    above,
    at_least,
    every_entry,
    finite,
    is_number,
    one_of,
    violations,
    within,
    without_repeats,
)
from guidepipe.stages.variants import split_name

REWARD_TERMS = tuple(RewardConfig.__dataclass_fields__)

# guidepipe.representations.NAMES, written out: importing the package here would load numpy for --help
REPRS = ("world", "egocentric", "pixel", "lidar")
LEARNED_NAME = re.compile(r"bc|afbc-[1-9][0-9]*")  # guidepipe.stages.variants.with_model's names
PLANNED_NAME = re.compile(rf"({LEARNED_NAME.pattern})\+plan")  # with lookahead (variants.PLAN_SUFFIX)
DEVICE_RE = re.compile(r"auto|cpu|cuda(:\d+)?|mps")
PIXEL_MIN = 17  # guidepipe.algos.networks.PixelCNN: kernels 5, 3, 3 at stride 2 leave 1 x 1 from 17 x 17
FOLDER_NAME = re.compile(
    r"[A-Za-z0-9._+-]+"
)  # collect.name is a folder of data/raw and a prefix of data/processed


def _evaluating(cfg: DictConfig) -> bool:
    """Whether ``agent.agents`` is played (``all`` plays pipeline.models and pipeline.evaluate_agents)."""
    return OmegaConf.select(cfg, "stage", default=None) == "evaluate"


def _scripted(cfg: DictConfig) -> bool:
    return cfg.collect.source == "scripted"


def _env_rules(s: str) -> list[Rule]:
    """``env`` and ``collect_env`` share the EnvConfig schema."""
    return [
        above(f"{s}.width", 0, "map width"),
        above(f"{s}.height", 0, "map height"),
        above(f"{s}.radius", 0, "player radius"),
        at_least(f"{s}.wall_margin", 0),
        above(f"{s}.step_size", 0, "distance moved per step"),
        above(f"{s}.leash", 0, "leash length"),
        Rule(
            f"{s}.step_size",
            lambda v, env: not is_number(v, False) or not is_number(env.leash, False) or v < env.leash,
            lambda env: (
                f"shorter than {s}.leash ({env.leash}): a step longer than the leash breaks it at once"
            ),
        ),
        at_least(f"{s}.max_steps", 1, "step limit of a game", integer=True),
        above(f"{s}.goal_radius", 0),
        at_least(f"{s}.n_obstacles", 0, integer=True),
        above(f"{s}.obstacle_min", 0, "smallest obstacle side"),
        Rule(
            f"{s}.obstacle_max",
            lambda v, env: is_number(v, False) and math.floor(v) >= math.ceil(env.obstacle_min),
            lambda env: (
                f"a number that leaves a whole side length between {s}.obstacle_min ({env.obstacle_min}) "
                "and itself (obstacle sides are whole units drawn from that range)"
            ),
        ),
        within(f"{s}.gamma", 0, 1, "discount factor", low_open=True),
        # NaN or inf weights made every reward and return of a dataset or an evaluation NaN or inf
        *(finite(f"{s}.rewards.{term}", "reward weight") for term in REWARD_TERMS),
    ]


def _human_rules(s: str, env: str) -> list[Rule]:
    """``human`` (evaluation, on ``env``) and ``collect_human`` (collection, on ``collect_env``) share
    the HumanConfig schema."""

    def leash(human) -> Any:
        return OmegaConf.select(human._get_root(), f"{env}.leash", default=None)

    return [
        within(f"{s}.epsilon", 0, 1, "probability of a random action"),
        within(f"{s}.hesitate", 0, 1, "probability of ignoring a taut leash"),
        within(f"{s}.pull_away", 0, 1, "probability of stepping away from the pull"),
        Rule(
            f"{s}.pull_away",
            lambda v, h: not (is_number(v, False) and is_number(h.hesitate, False)) or v + h.hesitate <= 1,
            lambda h: (
                f"at most 1 - {s}.hesitate ({h.hesitate}): one draw decides whether the human hesitates or "
                "pulls away on a taut leash, so the two probabilities add up to at most 1"
            ),
        ),
        at_least(f"{s}.follow_steps", 0, integer=True),
        Rule(
            f"{s}.taut_margin",
            lambda v, _: v is None or (is_number(v, False) and v >= 0),
            "a number >= 0, or null for the env's step_size / 4",
        ),
        Rule(
            f"{s}.taut_margin",
            lambda v, h: not is_number(v, False) or not is_number(leash(h), False) or v < leash(h),
            lambda h: (
                f"shorter than {env}.leash ({leash(h)}): the human feels the pull from a distance of "
                "leash - taut_margin, which must be more than 0"
            ),
        ),
    ]


RULES: tuple[Rule, ...] = (
    at_least("seed", 0, integer=True),
    *_env_rules("env"),
    *_env_rules("collect_env"),
    *_human_rules("human", "env"),
    *_human_rules("collect_human", "collect_env"),
    Rule(
        "agent.agents",
        lambda v, _: len(v) > 0,
        "a non-empty list of agent names, e.g. [baseline,bc] (evaluate plays these)",
        choice=True,
    ),
    Rule(
        "agent.agents",
        lambda v, agent: all(_agent_name_ok(str(name), agent) for name in v),
        lambda agent: (
            "a list of agents evaluate can play: baseline, oracle, bc, afbc-<critic width> (afbc-256), "
            "NAME+plan for a learned one with lookahead, or a name given a checkpoint with "
            f"+agent.checkpoints.NAME=path; not {', '.join(n for n in map(str, agent.agents) if not _agent_name_ok(n, agent))}"
        ),
        when=_evaluating,
        choice=True,
    ),
    Rule(
        "agent.checkpoints",
        lambda v, _: not set(v) & {"baseline", "oracle"},
        "free of the built-in names baseline and oracle (those agents take no checkpoint, and the "
        "checkpoint would never play): give it a name of its own, e.g. +agent.checkpoints.mine=path",
        when=_evaluating,
        choice=True,
    ),
    above("agent.temperature", 0, "1 samples the policy as trained, lower sharpens it"),
    at_least("agent.plan.horizon", 1, "simulated steps after each move", integer=True),
    at_least("agent.plan.rollouts", 1, "simulated continuations per move", integer=True),
    within("agent.plan.tolerance", 0, 1, "a collision rate", high_open=True),
    one_of(
        "agent.plan.search",
        PLAN_SEARCHES,
        "progress ranks moves by route progress, veto by safety alone",
    ),
    at_least("agent.plan.hold", 0, "steps an axis move is held in the simulated games", integer=True),
    at_least("agent.plan.margin", 0, "route units"),
    at_least("agent.plan.stall", 0, "steps over which route progress is measured (0: off)", integer=True),
    at_least("agent.plan.stall_progress", 0, "route units"),
    one_of("collect.source", ("scripted", "import"), "e.g. collect=import"),
    at_least("collect.games", 1, "the scripted source needs at least one game", integer=True, when=_scripted),
    at_least(
        "collect.games",
        0,
        "the first N recorded games; 0 imports all",
        integer=True,
        when=lambda cfg: not _scripted(cfg),
    ),  # fmt: skip
    Rule(
        "collect.name",
        lambda v, _: isinstance(v, str) and FOLDER_NAME.fullmatch(v) is not None and v not in (".", ".."),
        "one folder name under data/raw (letters, digits, . _ + -, e.g. collect.name=recorded-20): no "
        "slash, not empty",
        choice=True,
    ),
    at_least("collect.seed", 0, integer=True),
    at_least("collect.max_steps", 1, "step limit of a collected game", integer=True),
    every_entry("collect.obstacle_counts", 0, "obstacles per map; empty: collect_env.n_obstacles"),
    Rule(
        "collect.skills",
        lambda v, _: len(v) > 0,
        "a non-empty list (the scripted guide needs at least one skill level)",
        when=_scripted,
    ),
    at_least("collect.skills[].weight", 0, "mixing weight of the skill level"),
    Rule(
        "collect.skills",
        lambda v, _: not all(is_number(s.get("weight"), False) for s in v) or sum(s.weight for s in v) > 0,
        "a list of skill levels whose weights add up to more than 0 (a game's skill is drawn by weight)",
        when=_scripted,
    ),
    within("collect.skills[].pause_prob", 0, 1, "probability of starting a pause"),
    within("collect.skills[].wrong_move_prob", 0, 1, "probability of a random move"),
    at_least("collect.skills[].pause_len", 0, "mean pause length in steps", integer=True),
    at_least("collect.skills[].clearance", 0),
    at_least("collect.skills[].carrot_ahead", 0),
    within(
        "preprocess.val_fraction",
        0,
        1,
        "train needs both training and validation rows",
        low_open=True,
        high_open=True,
    ),
    at_least("preprocess.seed", 0, integer=True),
    one_of("repr.name", REPRS, "e.g. repr=lidar"),
    at_least("repr.n_rays", 1, "lidar rays per scan", integer=True),
    above("repr.max_range", 0, "lidar range"),
    at_least("repr.pixel_width", 1, "image width in pixels", integer=True),
    at_least("repr.pixel_height", 1, "image height in pixels", integer=True),
    *(
        Rule(
            f"repr.pixel_{side}",
            lambda v, r: not is_number(v, True) or v >= PIXEL_MIN or not _pixels_trained(r),
            f"at least {PIXEL_MIN} when pixel features are made (repr=pixel, or pixel in pipeline.reprs): "
            f"the policy's three strided convolutions need {PIXEL_MIN} x {PIXEL_MIN} pixels",
        )
        for side in ("width", "height")
    ),
    *(
        Rule(
            f"repr.{key}",
            lambda v, r: r.name != "pixel" or not v or not _features_made(r),
            f"{off} for repr=pixel: images take no appended features (repr.route, repr.pull_safety, "
            "repr.history and repr.human_clearance are for lidar, world and egocentric)",
            choice=True,
        )
        for key, off in (
            ("route", "false"),
            ("pull_safety", "false"),
            ("history", "0"),
            ("human_clearance", "false"),
        )
    ),
    at_least("repr.max_obstacles", 0, "obstacle slots of the world features", integer=True),
    at_least("repr.history", 0, "steps of the human's motion history; 0: none", integer=True),
    one_of("model.name", ("bc", "afbc"), "model=bc or model=afbc"),
    every_entry("model.hidden", 1, "widths of the policy's hidden layers", non_empty=True),
    at_least("model.critic_width", 1, "width of the critic's hidden layers", integer=True),
    one_of("model.filter", ("exp", "binary", "none"), "none is plain BC"),
    Rule(
        "model.filter",
        lambda v, model: (v == "none") == (model.get("name") == "bc"),
        lambda model: (
            f"consistent with model.name={model.get('name')}: BC trains without a filter (none) and "
            "AFBC with one (exp or binary); choose the model with model=bc or model=afbc"
        ),
        choice=True,
    ),
    at_least("model.beta", 0),
    above("model.w_max", 0, "cap of the filter weight"),
    within("model.target_update", 0, 1, "Polyak rate of the critic's target network", low_open=True),
    above("model.critic_lr", 0),
    at_least("train.epochs", 1, "the number of passes over the training set", integer=True),
    at_least("train.batch_size", 1, "the number of samples per update", integer=True),
    above("train.lr", 0, "learning rate"),
    above("train.keyframe_weight", 0, "1: every row weighs the same"),
    within("train.ema", 0, 1, "0 turns weight averaging off, e.g. 0.998", high_open=True),
    at_least("train.weight_decay", 0),
    at_least(
        "train.patience", 0, "epochs without improvement before stopping; 0: never stop early", integer=True
    ),
    at_least("train.seed", 0, integer=True),
    at_least("train.threads", 0, "0: every core this process may use", integer=True),
    at_least("train.max_updates_per_epoch", 0, "0: a full pass over the training set", integer=True),
    Rule(
        "train.device",
        lambda v, _: isinstance(v, str) and DEVICE_RE.fullmatch(v) is not None,
        "one of auto, cpu, cuda, cuda:N, mps (auto: cuda when present, else cpu)",
        choice=True,
    ),
    Rule(
        "pipeline.models",
        lambda v, _: len(v) > 0 and all(LEARNED_NAME.fullmatch(str(name)) for name in v),
        "a non-empty list of learned agent names: bc or afbc-<critic width>, e.g. [bc,afbc-256]",
        choice=True,
    ),
    Rule(
        "pipeline.evaluate_agents",
        lambda v, _: all(name in ("baseline", "oracle") or PLANNED_NAME.fullmatch(str(name)) for name in v),
        "a list of reference agents from baseline, oracle, and NAME+plan for learned agents with lookahead "
        "(e.g. afbc-256+plan; the learned agents themselves come from pipeline.models)",
        choice=True,
    ),
    Rule(
        "pipeline.evaluate_agents",
        lambda v, pipeline: all(base in pipeline.models for base, planned in map(split_name, v) if planned),
        "a list whose NAME+plan agents are trained by the pipeline: NAME must be in pipeline.models",
        choice=True,
    ),
    Rule(
        "pipeline.reprs",
        lambda v, _: all(name in REPRS for name in v),
        f"a list of representation names from {', '.join(REPRS)} (the comparison; [] runs none)",
        choice=True,
    ),
    Rule(
        "pipeline.reprs",
        lambda v, cfg: "pixel" not in v or not _appended(cfg),
        "free of pixel while the comparison's reprs append features (repr.route / repr.pull_safety / "
        "repr.history / repr.human_clearance apply to every repr of the comparison and images take none): set "
        "them off, e.g. repr.route=false repr.pull_safety=false as experiment=representations does",
        choice=True,
    ),
    at_least("evaluate.games", 1, "games per suite", integer=True),
    every_entry("evaluate.suites", 0, "obstacle counts, one suite each", non_empty=True),
    without_repeats("evaluate.suites", "each obstacle count is one suite of evaluate.games games"),
    at_least("evaluate.seed", 0, integer=True),
    at_least("evaluate.gifs", 0, integer=True),
    at_least("evaluate.workers", 0, "0: OMP_NUM_THREADS if set, else every core", integer=True),
    every_entry("evaluate.train_seeds", 0, "train.seed values; [] plays train.seed's checkpoint"),
    without_repeats("evaluate.train_seeds", "each seed's checkpoint plays once"),
    without_repeats("pipeline.reprs", "each representation is one row of the comparison"),
    without_repeats("pipeline.models", "each model is trained once"),
    without_repeats("pipeline.evaluate_agents", "each agent plays once"),
    without_repeats("agent.agents", "each agent plays once"),
)


# Stages that make features from the repr section and train on them (evaluate plays each checkpoint
# on the representation recorded in it; collect makes none).
FEATURE_STAGES = ("preprocess", "train", "all")


def _features_made(r: DictConfig) -> bool:
    return OmegaConf.select(r._get_root(), "stage", default=None) in FEATURE_STAGES


def _pixels_trained(r: DictConfig) -> bool:
    """Whether pixel features will be made and trained on: repr=pixel, or pixel in the comparison."""
    reprs = OmegaConf.select(r._get_root(), "pipeline.reprs") or []
    return _features_made(r) and (r.name == "pixel" or "pixel" in reprs)


def _agent_name_ok(name: str, agent: DictConfig) -> bool:
    base, planned = split_name(name)
    if base in ("baseline", "oracle"):
        return not planned
    return LEARNED_NAME.fullmatch(base) is not None or base in (agent.get("checkpoints") or {})


def _appended(pipeline: DictConfig) -> bool:
    """Whether the repr section (which the comparison's reprs share) appends flat features."""
    r = OmegaConf.select(pipeline._get_root(), "repr") or {}
    flags = ("route", "pull_safety", "human_clearance")
    return any(bool(r.get(key)) for key in flags) or int(r.get("history") or 0) > 0


def check_ranges(cfg: DictConfig) -> None:
    """Raise ConfigError naming every out-of-range value of ``cfg`` (one paragraph)."""
    found = violations(cfg, RULES)
    if not found:
        return
    stage = OmegaConf.select(cfg, "stage", default="STAGE")
    which = "value" if len(found) == 1 else "values"
    raise ConfigError(
        "; ".join(found) + f". Fix the {which}, in the override or in the conf/ file that sets "
        f"{'it' if len(found) == 1 else 'them'} (`guidepipe {stage} --help` lists every key with its default)."
    )
