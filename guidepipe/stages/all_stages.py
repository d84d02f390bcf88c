"""all: collect -> preprocess -> train (every model of pipeline.models) -> evaluate -> report.

Each stage reuses complete outputs addressed by its config, so a second run does the work once.
With ``pipeline.reprs`` set (experiment=representations: world, egocentric, pixel, lidar) each of
those representations is prepared, trained and evaluated first, and the comparison goes to
outputs/experiments/representations.json. Rows of earlier comparisons on the same data and the
same evaluation games are kept beside the new ones, so ``pipeline.reprs=[pixel]`` adds pixel to a
table that already holds the others; a row is replaced only by one of the same representation
settings (``repr.route``, ``repr.n_rays``, ...) and agent.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

from omegaconf import DictConfig, open_dict

from guidepipe.data import keys
from guidepipe.evaluation.seeds import train_seeds, with_train_seed
from guidepipe.files import atomic_write_text, run_dir
from guidepipe.stages import collect, evaluate, preprocess, report, train
from guidepipe.stages.variants import with_model, with_repr


def _train_all(cfg: DictConfig, tracker) -> dict[str, dict[int, dict]]:
    """Every model of pipeline.models, at each of evaluate.train_seeds when it names seeds (else at
    train.seed); each model's results by training seed."""
    preprocess.run(cfg, tracker)
    configs = [with_train_seed(cfg, s) for s in train_seeds(cfg)] or [cfg]
    trained: dict[str, dict[int, dict]] = {}
    for seeded in configs:
        for name in cfg.pipeline.models:
            fit = train.run(with_model(seeded, name), tracker)
            trained.setdefault(name, {})[int(seeded.train.seed)] = fit
    return trained


def _evaluate(cfg: DictConfig, tracker, agents: list[str], out: Path) -> dict:
    with open_dict(cfg):
        cfg.agent.agents = agents
    return evaluate.run(cfg, tracker, out_dir=out)


def comparison_context(cfg: DictConfig) -> dict:
    """What a comparison row was measured on: rows measured on other data or games are dropped."""
    from guidepipe.stages.evaluate import played_settings

    context = {
        "dataset": keys.raw_dir(cfg).name,
        "collect_hash": collect.fingerprint(cfg)["config_hash"],
        "evaluate_seed": int(cfg.evaluate.seed),
        "games": int(cfg.evaluate.games),
    }
    played_on = keys.digest(played_settings(cfg))  # the env and human of the games: other games else
    # written only when not the defaults, so a file of default games reads the same to older versions
    return context if played_on == default_played_on() else {**context, "played_on": played_on}


def row_key(row: dict) -> tuple[str, str]:
    """What a comparison row stands for: the representation's settings (``repr.route=false`` and
    ``true`` are two rows, its seeds one) and the agent. Rows from before the settings were recorded
    are keyed by the representation's name alone, apart from every row that has them."""
    from guidepipe.representations import settings_read

    recorded = row.get("repr_settings")
    # as settings_read keeps them now: a row recorded before the clearance's max_range counted is the
    # same row as one recorded after
    settings = (
        settings_read(recorded.get("name"), recorded.get("options") or {})
        if recorded
        else {"unrecorded": row["repr"]}
    )
    return json.dumps(settings, sort_keys=True), row["agent"]


@functools.cache
def default_played_on() -> str:
    """``played_on`` of the schema's env and human (paper, epsilon_follow): what rows written before
    the context recorded them were played on, unless the user changed them."""
    from omegaconf import OmegaConf

    from guidepipe.config import GuidepipeConfig
    from guidepipe.stages.evaluate import played_settings

    return keys.digest(played_settings(OmegaConf.structured(GuidepipeConfig)))


def merge_rows(previous: dict, context: dict, rows: list[dict]) -> list[dict]:
    """New rows, after the earlier rows of the same context whose settings and agent were not re-run.
    A context without ``played_on`` is of games on the default env and human (also one written before
    it was recorded: such rows are taken to be, unless the user had changed them)."""
    if previous.get("context") != context:
        return rows
    new = {row_key(r) for r in rows}
    return [r for r in previous.get("rows", []) if row_key(r) not in new] + rows


def comparison_row(repr_name: str, settings: dict, name: str, fits: dict[int, dict], success: dict) -> dict:
    """One line of the representation comparison. Its validation accuracy is the mean over the
    training seeds its success was averaged over (the seed summary's), not the first seed's."""
    played = {int(s) for r in success.values() for s in str(r.get("train_seeds") or "").split(",") if s}
    seeds = sorted(played & set(fits)) or sorted(fits)[:1]
    # a reused model whose summary.json is gone has no accuracy to report: left out (None if none)
    seeds = [s for s in seeds if fits[s].get("best_val_acc") is not None]
    val_acc = sum(float(fits[s]["best_val_acc"]) for s in seeds) / len(seeds) if seeds else None
    return {
        "repr": repr_name, "repr_settings": settings, "agent": name, "val_acc": val_acc,
        "val_acc_seeds": seeds, "success": success,
    }  # fmt: skip


def _compare_representations(cfg: DictConfig, tracker, out: Path) -> None:
    rows = []
    for repr_name in cfg.pipeline.reprs:
        variant = with_repr(cfg, repr_name)
        trained = _train_all(variant, tracker)
        result = _evaluate(variant, tracker, ["baseline", *cfg.pipeline.models], out / f"repr-{repr_name}")
        settings = report.repr_settings(variant.repr)
        for name, fits in trained.items():
            # over evaluate.train_seeds when set: the mean over seeds
            played = result.get("seed_summary") or result["results"]
            success = {r["suite"]: r for r in played if r["agent"] == name}
            rows.append(comparison_row(repr_name, settings, name, fits, success))
    path = Path(cfg.paths.root) / cfg.paths.outputs / "experiments" / "representations.json"
    context = comparison_context(cfg)
    previous = json.loads(path.read_text()) if path.exists() else {}
    rows = merge_rows(previous, context, rows)
    atomic_write_text(path, json.dumps({"context": context, "rows": rows}, indent=2))
    print(f"representation comparison: {path}")


def _chosen(names: tuple[str, ...]) -> list[str]:
    """The command line's overrides of the keys ``names`` (empty outside a Hydra run)."""
    return [o for o in keys.hydra_overrides() or [] if o.split("=", 1)[0] in names]


def _note_model_choice() -> None:
    """``all model=bc`` still trains every model of pipeline.models: say so rather than surprise."""
    chosen = _chosen(("model", "model.name"))
    if chosen:
        print(
            f"note: all trains every model of pipeline.models; {chosen[0]} only sets the options the "
            "models share (model.hidden, ...). To train one model, name it: pipeline.models=[bc] "
            "(or [afbc-256])."
        )


def _note_agent_choice() -> None:
    """``all agent=baseline`` still plays pipeline.evaluate_agents and pipeline.models (agent.agents is
    replaced by them), only greedily: it played every learned agent by argmax without a word."""
    chosen = _chosen(("agent", "agent.agents"))
    if chosen:
        effect = (
            "is replaced by them"
            if chosen[0].startswith("agent.agents")
            else "only sets how they play (agent.greedy, agent.temperature, agent.plan, ...)"
        )
        print(
            "note: all evaluates pipeline.evaluate_agents and pipeline.models, not agent.agents; "
            f"{chosen[0]} {effect}. "
            "To pick the agents, name them: pipeline.evaluate_agents=[baseline] pipeline.models=[bc], "
            "or run guidepipe evaluate with the agent choice."
        )


def run(cfg: DictConfig, tracker) -> dict:
    _note_model_choice()
    _note_agent_choice()
    out = run_dir(cfg, "all")
    collect.run(cfg, tracker)
    if cfg.pipeline.reprs:
        _compare_representations(cfg, tracker, out)
    _train_all(cfg, tracker)
    agents = [*cfg.pipeline.evaluate_agents, *cfg.pipeline.models]
    result = _evaluate(cfg, tracker, agents, out / "evaluate")
    report.run(cfg, tracker)
    return {"evaluate": result["run_dir"]}
