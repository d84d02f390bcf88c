"""Build the agents named in ``agent.agents``: baseline, oracle, or learned checkpoints."""

from __future__ import annotations

import shlex
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from guidepipe.agents.baseline import BaselineAgent
from guidepipe.env.params import EnvParams
from guidepipe.errors import GuidepipeError
from guidepipe.evaluation.seeds import tagged, train_seeds, with_train_seed
from guidepipe.validation import LEARNED_NAME


def build_oracle(params: EnvParams, seed: int):
    """The scripted guide at expert skill: the ceiling reference."""
    from guidepipe.agents.scripted import ScriptedGuide
    from guidepipe.config import SkillConfig

    return ScriptedGuide(params, [SkillConfig(name="expert")], seed=seed)


def checkpoint_for(cfg: DictConfig, name: str) -> Path | None:
    """Checkpoint of a learned agent: explicit ``agent.checkpoints[name]`` or the one ``train`` made
    for this config (see guidepipe.stages.train.checkpoint_dir)."""
    from guidepipe.stages.variants import split_name

    root = Path(cfg.paths.root)
    name = split_name(name)[0]  # afbc-256+plan plays afbc-256's checkpoint
    if name in cfg.agent.checkpoints:
        path = Path(cfg.agent.checkpoints[name])
        path = path if path.is_absolute() else root / path
        return path / "best.pt" if path.is_dir() else path  # a checkpoint folder stands for its best.pt
    from guidepipe.stages.checkpoints import checkpoint_for_agent

    return checkpoint_for_agent(cfg, name)


def build_agents(cfg: DictConfig, params: EnvParams) -> dict:
    """Agents by name, in the configured order. Learned agents without a checkpoint are skipped
    with a note naming the command that trains them, unless given explicitly. With
    ``evaluate.train_seeds`` a learned agent is built once per seed's checkpoint, as ``bc@seed1``."""
    from guidepipe.stages.variants import split_name

    seeds = train_seeds(cfg)
    named = {split_name(str(name))[0] for name in cfg.agent.agents}
    unused = [name for name in cfg.agent.checkpoints if name not in named]
    if unused:  # +agent.checkpoints.mine=... without mine in agent.agents played the defaults silently
        listed = ",".join([*map(str, cfg.agent.agents), *unused])
        print(
            f"note: agent.checkpoints names {', '.join(unused)}, which agent.agents={list(cfg.agent.agents)} "
            f'does not play; add it to play it ("agent.agents=[{listed}]").'
        )
    agents = {}
    for name in cfg.agent.agents:
        base, planned = split_name(name)
        if name == "baseline":
            agents[name] = BaselineAgent()
        elif name == "oracle":
            agents[name] = build_oracle(params, seed=cfg.evaluate.seed)
        elif base in cfg.agent.checkpoints:  # a named checkpoint: played as given, whatever the seeds
            agents[name] = _learned_agent(cfg, params, base, planned)
        elif LEARNED_NAME.fullmatch(base):
            missing = []
            for seed in seeds or [None]:
                seeded = cfg if seed is None else with_train_seed(cfg, seed)
                path = checkpoint_for(seeded, base)
                if path is None or not path.exists():
                    missing.append(seed)
                    continue
                agents[tagged(name, seed)] = _learned_agent(seeded, params, base, planned)
            if missing:
                _note_missing(cfg, name, base, missing)
        else:
            raise GuidepipeError(
                f"agent.agents names '{name}', which is not an agent: use baseline, oracle, bc, "
                "afbc-128, afbc-256, afbc-512, a name given a path in agent.checkpoints, or any of "
                "these learned names with +plan (lookahead at inference, e.g. afbc-256+plan)."
            )
    if not agents:
        first = split_name(str(cfg.agent.agents[0]))[0]  # bc+plan plays bc's checkpoint: train bc
        raise GuidepipeError(
            f"none of agent.agents={list(cfg.agent.agents)} has a checkpoint for this dataset, so there is "
            f"nothing to evaluate; train them first (e.g. {_train_command(cfg, first)}) "
            "or add baseline to agent.agents."
        )
    return agents


def _learned_agent(cfg: DictConfig, params: EnvParams, base: str, planned: bool):
    """Learned agent ``base`` from the checkpoint this config names (with lookahead if ``planned``)."""
    from guidepipe.agents.learned import LearnedAgent

    path = checkpoint_for(cfg, base)
    if path is None or not path.exists():
        raise GuidepipeError(
            f"agent.checkpoints.{base} points to {path}, which does not exist; give the path "
            "of a best.pt written by `guidepipe train` (outputs/checkpoints/*/best.pt)."
        )
    agent = LearnedAgent.from_checkpoint(
        path,
        params,
        device=cfg.train.device,
        greedy=cfg.agent.greedy,
        temperature=cfg.agent.temperature,
        loop_breaking=cfg.agent.loop_breaking,
        seed=cfg.evaluate.seed,
        pull_shield=cfg.agent.pull_shield,
    )
    agent.name = base
    if base not in cfg.agent.checkpoints:  # found by this config: was it trained on today's data?
        from guidepipe.stages.checkpoints import data_changed
        from guidepipe.stages.variants import with_model

        changed = data_changed(with_model(cfg, base), path)
        if changed:
            print(f"note: {changed}; played as it is (train it again with: {_train_command(cfg, base)}).")
    return _with_lookahead(agent, cfg, params) if planned else agent


def _note_missing(cfg: DictConfig, name: str, base: str, seeds: list[int | None]) -> None:
    """One note for a learned agent without a checkpoint (for some of evaluate.train_seeds)."""
    if seeds == [None]:
        found = same_data_checkpoints(cfg, base)
        others = [entry for entry in found if not entry.endswith("()")]
        older = [entry.removesuffix(" ()") for entry in found if entry.endswith("()")]
        elsewhere = (
            f" Trained on this data with other settings: {'; '.join(others)}; add those overrides "
            f"to this command to evaluate it, or name it with +agent.checkpoints.{base}=PATH."
            if others
            else ""
        )
        if older:  # its address differs by the features' or the simulator's version alone
            elsewhere += (
                f" Trained with these settings by an earlier guidepipe version (older features or "
                f"simulator), so not reused: {'; '.join(older)}; name it with +agent.checkpoints.{base}=PATH "
                "to play it anyway."
            )
        elsewhere += _without_pull_flags(cfg, base)
        path = checkpoint_for(cfg, base)
        if (
            path is not None and (path.parent / "last.pt").is_file()
        ):  # a training stopped before its first best
            how = f"its training was stopped early; finish it with: {_train_command(cfg, base)} train.resume=true"
        else:
            how = f"train it with: {_train_command(cfg, base)}"
        print(
            f"note: no checkpoint for agent '{name}' on this dataset with these settings; skipped ({how}).{elsewhere}"
        )
        return
    command = shlex.split(_train_command(with_train_seed(cfg, seeds[0]), base))
    command = [t for t in command if not t.startswith("train.seed=")]
    listed = ",".join(str(s) for s in seeds)
    command = [*command[:2], *(["-m"] if len(seeds) > 1 else []), *command[2:], f"train.seed={listed}"]
    print(
        f"note: no checkpoint for agent '{name}' with train.seed {listed} (evaluate.train_seeds) on "
        f"this dataset with these settings; those seeds are skipped (train them with: {shlex.join(command)})."
    )


def _without_pull_flags(cfg: DictConfig, base: str) -> str:
    """A pointer to the agent's model without the pull flags, where there is one: models trained before
    they became lidar's default (session 22) sit at the address with ``repr.pull_safety=false``."""
    if not OmegaConf.select(cfg, "repr.pull_safety", default=False) or base in cfg.agent.checkpoints:
        return ""
    off = cfg.copy()
    off.repr.pull_safety = False
    path = checkpoint_for(off, base)
    if path is None or not path.is_file():
        return ""
    return (
        f" A model without the pull flags (lidar's default before session 22) is trained: {path}; add "
        "repr.pull_safety=false to this command to evaluate it."
    )


def _data_address(config: dict, names: tuple[str, ...]) -> dict:
    """The data sections of a resolved config as they are hashed (guidepipe.data.keys.sections), so
    spellings of the same data agree; a config from before collect_human existed has its ``human``."""
    from guidepipe.data.keys import sections

    if "collect_human" not in config and "human" in config:
        config = {**config, "collect_human": config["human"]}
    return sections(OmegaConf.create(config), names)


def same_data_checkpoints(cfg: DictConfig, name: str, limit: int = 3) -> list[str]:
    """Checkpoints of agent ``name`` trained on this config's data (same collect, env, human, repr and
    preprocess sections) with other model or train settings, each as ``path (key: ours -> theirs)``;
    ``path ()`` when no setting differs (an earlier version's features or simulator: another address).

    What a user most often forgot is to repeat a train override (train.epochs=...) for evaluate.
    """
    from guidepipe.algos.checkpoint import load_checkpoint
    from guidepipe.data.keys import describe_changes
    from guidepipe.stages.checkpoints import TRAIN_SECTIONS, checkpoint_dir
    from guidepipe.stages.variants import with_model

    wanted = with_model(cfg, name)
    folder, ours = checkpoint_dir(wanted), OmegaConf.to_container(wanted, resolve=True)
    data_sections = tuple(s for s in TRAIN_SECTIONS if s not in ("model", "train"))
    our_data = _data_address(ours, data_sections)
    found = []
    for best in sorted(folder.parent.glob(f"{folder.name.rsplit('-', 1)[0]}-*/best.pt")):
        try:
            theirs = load_checkpoint(best).get("config", {})
            if _data_address(theirs, data_sections) != our_data:
                continue
        except (GuidepipeError, KeyError, AttributeError, TypeError):  # a config of another layout
            continue
        found.append(f"{best} ({describe_changes(_learned(ours), _learned(theirs))})")
    return found[:limit]


def _learned(config: dict) -> dict:
    """The model and train sections of a resolved config, without the keys that change how a run is
    carried out (train.threads, ...), not what it learns."""
    from guidepipe.stages.checkpoints import NOT_HASHED_TRAIN

    return {
        s: {k: v for k, v in config.get(s, {}).items() if s != "train" or k not in NOT_HASHED_TRAIN}
        for s in ("model", "train")
    }


def _with_lookahead(agent, cfg: DictConfig, params: EnvParams):
    """The learned agent with lookahead; it plans with the human model it is evaluated against."""
    from guidepipe.agents.lookahead import LookaheadAgent

    if cfg.agent.greedy:
        raise GuidepipeError(
            f"agent '{agent.name}+plan' samples its moves, and agent.greedy=true asks for the argmax; set "
            "agent.greedy=false (the default agent config) to evaluate agents with lookahead."
        )
    # PlanConfig's fields are the agent's keywords
    plan = OmegaConf.to_container(cfg.agent.plan, resolve=True)
    return LookaheadAgent(agent, params, seed=int(cfg.evaluate.seed), **plan)


MODEL_CHOICE_KEYS = ("model=", "model.name=", "model.filter=", "model.critic_width=")


def _train_command(cfg: DictConfig, name: str) -> str:
    """The train command whose checkpoint this evaluation would find: this run's data, repr, train
    and paths overrides (as the preprocess hints keep them), with the model of agent ``name``."""
    from guidepipe.data import keys
    from guidepipe.stages.checkpoints import TRAIN_SECTIONS
    from guidepipe.stages.variants import with_model

    line = shlex.split(keys.command("train", with_model(cfg, name), TRAIN_SECTIONS))
    kept = [t for t in line[2:] if not t.startswith(MODEL_CHOICE_KEYS)]
    kind, _, width = name.partition("-")
    model = [f"model={kind}", *([f"model.critic_width={width}"] if width else [])]
    return shlex.join(["guidepipe", "train", *model, *kept])
