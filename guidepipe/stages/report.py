"""report: the paper's Table 1 beside ours, training curves, success vs obstacles, GIFs.

Inputs: the latest evaluate run (or ``report.results``), the last.pt beside each checkpoint its agents
played (found from the evaluation's root), and outputs/experiments/representations.json when that
experiment ran.
Writes outputs/report/report.md and report.html (the same content) and logs them to MLflow.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict, fields
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from guidepipe.data.atomic import atomic_dir
from guidepipe.data.keys import source_tags
from guidepipe.files import sha256
from guidepipe.report import tables
from guidepipe.report.html import to_html
from guidepipe.report.results_file import evaluation_root, find_results
from guidepipe.representations import REGISTRY, options_read, settings_read
from guidepipe.representations.base import OPTIONAL, Options


def training_runs(cfg: DictConfig, learned: dict | None = None, root: Path | None = None) -> dict[str, dict]:
    """Training history, by run folder name, of the evaluated agents' checkpoints (``learned``,
    results.json's ``learned_agents``: under outputs/checkpoints/, a run dir, agent.checkpoints), or
    of every checkpoint under outputs/checkpoints/ for results older than that key. ``root``: the
    evaluation's paths.root (this run's by default), which relative checkpoint paths start from."""
    root = Path(cfg.paths.root) if root is None else root
    folder = root / cfg.paths.outputs / "checkpoints"
    if learned is None:
        files = sorted(folder.glob("*/last.pt")) if folder.exists() else []
    else:
        files = _evaluated_histories(learned, root, folder)
    from guidepipe.algos.trainer import load_checkpoint

    runs = {}
    for path in files:
        if path.parent.name in runs:
            continue
        ckpt = load_checkpoint(path)
        runs[path.parent.name] = {
            "model": ckpt["model"],
            "history": ckpt.get("history", []),
            "repr": repr_label(ckpt.get("representation", {})),
            "settings": _settings_but_seed(ckpt.get("config", {})),  # equal for the seeds of one agent
            "seed": (ckpt.get("config") or {}).get("train", {}).get("seed"),  # None: not recorded
        }
    return runs


def _evaluated_histories(learned: dict, root: Path, folder: Path) -> list[Path]:
    """The files holding the training history of the checkpoints the evaluated agents played, with a
    note naming the agents whose checkpoint is gone, or whose bytes differ from the sha256 the
    results record (retrained under the same address since: another model's history)."""
    played: dict[tuple, list[str]] = {}
    for name, source in learned.items():  # bc and bc+plan play one checkpoint: one note names both
        key = (source.get("checkpoint", ""), source.get("run"), source.get("sha256"))
        played.setdefault(key, []).append(name)
    files = []
    for (checkpoint, run, sha), names in played.items():
        agents = f"{' and '.join(names)}'s checkpoint"
        found = _played_checkpoint(root / checkpoint, run, folder, sha)
        if found is None:
            print(
                f"note: {agents} {root / checkpoint} is missing (moved or deleted since this "
                "evaluation); its training curve is left out."
            )
        elif sha is not None and sha256(found) != sha:
            print(f"note: {agents} {found} changed since this evaluation; its training curve is left out.")
        else:
            last = found.parent / "last.pt"  # its history runs to the last epoch, best.pt's to the best
            files.append(last if last.is_file() else found)
    return files


def _played_checkpoint(path: Path, run: str | None, folder: Path, sha: str | None) -> Path | None:
    """The checkpoint an agent played: at its recorded path, or in its run's folder under
    outputs/checkpoints/ (results made before that folder moved); for results that record no sha256,
    that folder's last.pt stands for it, as it did before they did."""
    candidates = [path, folder / str(run) / path.name]
    if sha is None:
        candidates.append(folder / str(run) / "last.pt")
    return next((c for c in candidates if c.is_file() and c.parent.name == run), None)


def repr_label(representation: dict) -> str:
    """``lidar+route``: the representation's name and the appended features it was trained with,
    then the options it uses that are not the defaults: ``lidar+route (n_rays=180)``."""
    name, options = representation.get("name", "?"), representation.get("options", {})
    extras = [
        label
        for label, on in (
            ("route", options.get("route")),
            ("pulls", options.get("pull_safety")),
            (f"history{options.get('history')}", options.get("history")),
            ("clearance", options.get("human_clearance")),
        )
        if on
    ]
    defaults = {f.name: f.default for f in fields(Options)}
    uses = [k for k in options_read(name, options) if k not in OPTIONAL] if name in REGISTRY else ()
    changed = [f"{k}={options[k]:g}" for k in uses if k in options and options[k] != defaults[k]]
    return "+".join([name, *extras]) + (f" ({', '.join(changed)})" if changed else "")


def _changed_from_preset(results: dict, key: str, group: str) -> str:
    """`` (epsilon=0.4)``: the values the evaluation played with that differ from its preset's
    (``conf/<group>/<name>.yaml`` over the schema's defaults); empty when none do or the preset is
    unknown, a caveat when the results (an older guidepipe's) do not record them."""
    from guidepipe.cli import conf_dir
    from guidepipe.config import GuidepipeConfig
    from guidepipe.data.keys import load_group, resolved_human

    played, name = results.get(f"{key}_settings"), results.get(key)
    if played is None:  # results of a guidepipe from before they were recorded
        return " (its values not recorded)"
    if not isinstance(played, dict) or not (conf_dir() / group / f"{name}.yaml").is_file():
        return ""
    try:  # the preset as Hydra composes it: its defaults list (noisy: epsilon_follow) first
        schema = OmegaConf.structured(GuidepipeConfig)[key]
        preset = OmegaConf.to_container(
            OmegaConf.merge(schema, load_group(conf_dir(), group, name)), resolve=True
        )
    except Exception:  # a preset this guidepipe cannot read (another version's keys): named only
        return ""
    if key == "human":
        step = (results.get("env_settings") or {}).get("step_size", 2.0)
        preset = resolved_human(preset, step)
    changed = [f"{k}={v}" for k, v in played.items() if k in preset and preset[k] != v and k != "name"]
    return f" ({', '.join(changed)})" if changed else ""


def repr_settings(repr_cfg) -> dict:
    """The settings of the ``repr`` section that change the features (the representation's name,
    the options it uses and the appended features): what tells two representation rows apart."""
    return settings_read(str(repr_cfg.name), asdict(Options.from_cfg(repr_cfg)))


def run(cfg: DictConfig, tracker) -> dict:
    from guidepipe.report import plots

    results_path, results = find_results(cfg)
    out = Path(cfg.paths.root) / cfg.report.dir
    with atomic_dir(out) as tmp:  # an interrupted report leaves the previous one in place
        _write_report(cfg, tmp, results, results_path, plots)
    # which evaluation it reports, so the UI can match the two runs
    tags = {"stage": "report", "results": str(results_path), "env": results.get("env", "")}
    tags |= source_tags((results.get("learned_agents") or {}).values())  # the data its agents learned from
    with tracker.run("report", tags=tags):
        tracker.log_params({"results": str(results_path), "games": results.get("games", "")})
        tracker.log_config(OmegaConf.to_container(cfg, resolve=True))
        tracker.log_artifact(str(out), artifact_path="report")
    print(f"report: {out / 'report.md'} and {out / 'report.html'}")
    return {"report": str(out / "report.md")}


def _write_report(cfg: DictConfig, tmp: Path, results: dict, results_path: Path, plots) -> None:
    rows = results["rows"]
    summary = results.get("seed_summary") or []
    if not any(r.get("train_seeds") for r in summary):
        summary = []  # only the baseline or oracle played: nothing was averaged over training seeds
    headline = summary or rows  # over training seeds, when evaluate.train_seeds named them
    (tmp / "figures").mkdir()
    sections = [_table1_section(headline)]
    if summary:
        sections.append(
            (
                f"Learned agents over training seeds {', '.join(map(str, results.get('train_seeds', [])))}",
                "table",
                tables.seeds_table(summary),
            )
        )
    sections.append(("All agents and suites", "table", tables.full_table(rows)))
    plots.success_vs_obstacles(headline, tmp / "figures" / "success_vs_obstacles.png")
    sections.append(("Success against obstacle count", "image", "figures/success_vs_obstacles.png"))
    root = evaluation_root(cfg, results, results_path)
    sections += _training_sections(cfg, tmp, plots, results.get("learned_agents"), root)
    sections += _representation_sections(cfg, root)
    sections += _gif_sections(results, results_path, tmp)
    env = results["env"] + _changed_from_preset(results, "env", "env")
    human = results["human"] + _changed_from_preset(results, "human", "human")
    intro = (
        f"Evaluation: env `{env}`, human model `{human}`, {results['games']} games "
        f"per suite, suite seed {results['seed']}; every agent played the same games with the same human "
        f"noise. Success intervals are 95% Wilson intervals, paired differences (vs) 95% Newcombe intervals "
        f"for paired proportions. Source: `{results_path}`."
    )
    if summary:
        intro += (
            " Learned agents played once per training seed (`agent@seedS`); their means over seeds "
            "have 95% intervals from resampling both games and seeds (pigeonhole bootstrap; at least "
            "as wide as if every seed's games were independent games)."
        )
    if (results.get("agent_settings") or {}).get("pull_shield"):
        intro += (
            " Learned agents played with the pull shield (`agent.pull_shield=true`): robot moves whose "
            "taut leash starts an unsafe follow run were not played."
        )
    learned = results.get("learned_agents") or {}
    datasets = sorted({source.get("dataset", "?") for source in learned.values()})
    if datasets:
        intro += f" Learned agents trained on: {', '.join(f'`{d}`' for d in datasets)}."

    (tmp / "report.md").write_text(_to_markdown(intro, sections))
    (tmp / "report.html").write_text(to_html("guidepipe report", intro, sections, base=tmp))


def _table1_section(rows: list[dict]) -> tuple:
    """The paper's Table 1 beside ours; without its suites (evaluate.suites=[3]) a note, not a table
    of headers only."""
    title = "Table 1: success rate (%), the paper beside ours"
    header, body = tables.table1(rows)
    if body:
        return (title, "table", (header, body))
    note = f"None of the paper's suites ({', '.join(tables.PAPER_TABLE1)}) was played"
    return (title, "text", f"{note}; `evaluate.suites=[0,1,3]` plays them.")


def _training_sections(
    cfg: DictConfig, tmp: Path, plots, learned: dict | None = None, root: Path | None = None
) -> list:
    """Figures 2 and 3 and the training table, from the checkpoints of the evaluated agents (every
    checkpoint under outputs/checkpoints/ for results older than the ``learned_agents`` key), found
    from ``root``, the evaluation's paths.root."""
    if learned == {}:  # baseline and oracle only: the checkpoints on disk were not what played
        return [("Training runs", "text", "No learned agent played in this evaluation.")]
    runs = training_runs(cfg, learned, root)
    if learned:
        used = {source["run"]: source.get("dataset", "?") for source in learned.values()}
        runs = {n: r | {"dataset": used[n]} for n, r in runs.items() if n in used}
    sections = []
    afbc = {n: r for n, r in runs.items() if r["model"]["filter"] != "none" and r["history"]}
    if afbc:
        default = {n: r for n, r in afbc.items() if r["model"]["critic_width"] == cfg.model.critic_width}
        default, afbc = _by_agent(default or afbc), _by_agent(afbc)
        plots.accuracy_curves(
            default, tmp / "figures" / "afbc_accuracy.png", "AFBC accuracy per epoch (Figure 2)"
        )
        sections.append(
            (
                "AFBC training accuracy (the paper's Figure 2; paper: 84%)",
                "image",
                "figures/afbc_accuracy.png",
            )
        )
        plots.accuracy_curves(
            afbc, tmp / "figures" / "critic_widths.png", "Accuracy per critic width (Figure 3)"
        )
        sections.append(
            (
                "Accuracy per critic width 128/256/512 (the paper's Figure 3)",
                "image",
                "figures/critic_widths.png",
            )
        )
    if runs:
        header = [
            "run",
            "dataset",
            "repr",
            "filter",
            "critic width",
            "train seed",
            "epochs",
            "best train acc %",
            "best val acc %",
        ]
        body = [
            [
                n,
                r.get("dataset", "?"),
                r["repr"],
                r["model"]["filter"],
                _critic_width(r["model"]),
                "?" if r.get("seed") is None else str(r["seed"]),
                str(len(r["history"])),
                f"{100 * max(h['train_acc'] for h in r['history']):.1f}",
                f"{100 * max(h['val_acc'] for h in r['history']):.1f}",
            ]
            for n, r in sorted(runs.items(), key=_seed_order)
            if r["history"]
        ]
        sections.append(("Training runs", "table", (header, body)))
    return sections


def _seed_order(item: tuple[str, dict]) -> tuple:
    """Training table order: the seeds of one agent (equal but for the seed) side by side, by seed;
    folders are named after a hash, which scattered them."""
    name, run = item
    seed = run.get("seed")
    return (name.rsplit("-", 1)[0], run.get("settings", ""), seed is not None, seed or 0, name)


def _by_agent(runs: dict[str, dict]) -> dict[str, list[list[dict]]]:
    """Epoch histories grouped by agent and representation (``afbc-256 lidar+route``): runs of one
    agent that differ by training seed are one group; the run's folder name where settings differ."""
    keyed: dict[tuple[str, str], dict[str, list[dict]]] = {}
    for name, run in runs.items():
        model = run["model"]
        label = f"afbc-{model['critic_width']}" if model["filter"] != "none" else "bc"
        keyed.setdefault((f"{label} {run['repr']}", run.get("settings", name)), {})[name] = run["history"]
    labels = [label for label, _ in keyed]
    return {
        (label if labels.count(label) == 1 else f"{label} {next(iter(members))}"): list(members.values())
        for (label, _), members in keyed.items()
    }


def _settings_but_seed(config: dict) -> str:
    """What a training run learned from and how, except its seed: runs equal here are seeds of one agent."""
    from guidepipe.data.keys import import_held, resolved_human, used_repr_options
    from guidepipe.stages.checkpoints import NOT_HASHED_TRAIN, TRAIN_SECTIONS

    kept = {k: config.get(k) for k in TRAIN_SECTIONS if k != "train"}  # what the checkpoint key hashes
    if isinstance(kept.get("collect"), dict) and kept["collect"].get("source") == "import":
        kept["collect"], kept["collect_env"] = import_held(kept["collect"], kept.get("collect_env"))
    if isinstance(kept.get("repr"), dict):  # as hashed: a switch newer than a run and off is no setting
        kept["repr"] = used_repr_options(kept["repr"])
    human = kept["collect_human"] or config.get("human")  # checkpoints from before collect_human: its human
    if isinstance(human, dict):  # the taut margin as a number, however it was spelt
        kept["collect_human"] = resolved_human(human, (config.get("collect_env") or {}).get("step_size", 2.0))
    kept["train"] = {k: v for k, v in config.get("train", {}).items() if k not in (*NOT_HASHED_TRAIN, "seed")}
    return json.dumps(kept, sort_keys=True, default=str)


def _critic_width(model: dict) -> str:
    return "-" if model["filter"] == "none" else str(model["critic_width"])  # BC has no critic


def _representation_sections(cfg: DictConfig, root: Path | None = None) -> list:
    """The representation comparison, one line per representation and agent (``pipeline.models``
    may hold more than BC), titled with the data and games it was measured on: those can differ
    from the evaluation the rest of the report shows. Read from the evaluation's root (``root``)
    where it ran there, else from this run's."""
    roots = [r for r in (root, Path(cfg.paths.root)) if r is not None]
    found = [r / cfg.paths.outputs / "experiments" / "representations.json" for r in roots]
    path = next((p for p in found if p.exists()), found[-1])
    if not path.exists():
        return [("Representations", "text", "Not run yet: `guidepipe all experiment=representations`.")]
    comparison = json.loads(path.read_text())
    rows = comparison["rows"]
    suites = sorted({k for r in rows for k in r["success"]})
    seeded = any(max((x.get("n_seeds") or 1 for x in r["success"].values()), default=1) > 1 for r in rows)
    val_header = "val acc % (mean over the seeds)" if seeded else "val acc %"
    header = ["repr", "agent", val_header, *[f"success {s}" for s in suites]]
    body = [
        [
            _comparison_repr(r),
            r.get("agent", "bc"),
            _comparison_val_acc(r),
            *[tables.rate_cell(r["success"].get(s)) for s in suites],
        ]
        for r in rows
    ]
    context = comparison.get("context") or {}
    measured = (
        f"; data {context['dataset']}, {context['games']} games per suite, suite seed {context['evaluate_seed']}"
        if {"dataset", "games", "evaluate_seed"} <= set(context)
        else ""
    )
    return [(f"Representations (paper: lidar best{measured})", "table", (header, body))]


def _comparison_repr(row: dict) -> str:
    """``lidar+route``, from the settings the row was measured with; rows written before those were
    recorded say so rather than pass for the default settings."""
    if row.get("repr_settings"):
        return repr_label(row["repr_settings"])
    return f"{row['repr']} (settings not recorded)"


def _comparison_val_acc(row: dict) -> str:
    """The validation accuracy, over the same training seeds as the row's success (``x 3 seeds``);
    rows written before that were the first seed's alone: named so."""
    if row.get("val_acc") is None:
        return "?"
    cell = f"{100 * row['val_acc']:.1f}"
    seeds = row.get("val_acc_seeds")
    if seeds is not None:
        return cell + (f" x {len(seeds)} seeds" if len(seeds) > 1 else "")
    played = [x for x in row["success"].values() if (x.get("n_seeds") or 1) > 1]
    return f"{cell} (seed {str(played[0]['train_seeds']).split(',')[0]} only)" if played else cell


def _gif_sections(results: dict, results_path: Path, tmp: Path) -> list:
    """The run's GIFs: those its results file names (results before version 6 name none: every GIF in
    the gifs/ beside it), with a note naming any that are gone."""
    folder = results_path.parent / "gifs"
    named = results.get("gifs")
    gifs = sorted(folder / name for name in named) if named is not None else sorted(folder.glob("*.gif"))
    lost = [gif.name for gif in gifs if not gif.is_file()]
    if lost:
        print(
            f"note: {len(lost)} of the GIFs {results_path} names are missing from {folder} "
            f"({', '.join(lost[:3])}{', ...' if len(lost) > 3 else ''}); the report shows the others. "
            "`guidepipe evaluate evaluate.reuse=false` with the same settings writes them again."
        )
    gifs = [gif for gif in gifs if gif.is_file()]
    if not gifs:
        return []
    (tmp / "gifs").mkdir()
    for gif in gifs:
        shutil.copy2(gif, tmp / "gifs" / gif.name)
    return [("Episodes (success, collision, loop)", "gifs", [f"gifs/{g.name}" for g in gifs])]


def _to_markdown(intro: str, sections: list) -> str:
    parts = ["# guidepipe report", "", intro, ""]
    for title, kind, content in sections:
        parts += [f"## {title}", ""]
        if kind == "table":
            parts.append(tables.markdown(*content))
        elif kind == "image":
            parts.append(f"![{title}]({content})")
        elif kind == "gifs":
            parts += [f"![{Path(g).stem}]({g})" for g in content]
        else:
            parts.append(content)
        parts.append("")
    return "\n".join(parts)
