"""evaluate: every agent plays the same suites of games; rates with intervals, to files and MLflow."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import partial
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf
from rich.console import Console

from guidepipe.config import env_params, no_map_error
from guidepipe.data.atomic import atomic_dir
from guidepipe.data.keys import dataset_tags, source_tags
from guidepipe.env.human import COLLISION_CAUSES
from guidepipe.env.maps import NoSolvableMapError
from guidepipe.errors import GuidepipeError
from guidepipe.evaluation.agents import build_agents
from guidepipe.evaluation.metrics import (
    PAIRED_COLUMNS,
    ROW_KEYS,
    format_rate,
    is_missing,
    loop_flags,
    stall_flags,
    summarize,
)
from guidepipe.evaluation.parallel import play_all, worker_count
from guidepipe.evaluation.rollout import make_suite, play
from guidepipe.evaluation.seeds import (
    SEED_TAG,
    partners,
    split_seed,
    summary_rows,
    train_seeds,
)
from guidepipe.files import atomic_write, atomic_write_text, run_dir
from guidepipe.progress import plays_progress, step_progress
from guidepipe.stages.evaluate_cache import (
    SCRIPTED,
    agent_settings,
    cache_dir,
    cached_rows,
    checkpoint_shas,
    copy_results,
    store,
)
from guidepipe.stages.evaluate_plays import load_play, play_dirs, store_play
from guidepipe.stages.variants import PLAN_SUFFIX, split_name

PAIRED_KEYS = tuple(key for keys in PAIRED_COLUMNS.values() for key in keys)  # each with its interval
LOOKAHEAD_KEYS = ("lookahead_searched_rate", "lookahead_replaced_rate")  # agents with lookahead only
# results.csv's header whoever played: a comparison without its partner (no baseline played) or a
# lookahead rate of an agent without lookahead is an empty cell, so every reader meets one header
RESULTS_COLUMNS = (*ROW_KEYS, "n_obstacles", *PAIRED_KEYS, *LOOKAHEAD_KEYS)


def run(cfg: DictConfig, tracker, out_dir: Path | None = None) -> dict:
    params = env_params(cfg.env, cfg.human)
    agents = build_agents(cfg, params)
    _check_obstacle_slots(agents, [int(k) for k in cfg.evaluate.suites])
    out = out_dir or run_dir(cfg, "evaluate")
    shas = checkpoint_shas(cfg, agents)  # once: for the addresses and results.json
    cache = cache_dir(cfg, agents, shas)
    sources = _learned_sources(agents, shas)
    tags = {"stage": "evaluate", "env": cfg.env.name, "human": cfg.human.name}
    learned = [name for name in agents if name not in SCRIPTED]
    tags |= source_tags(sources.values())  # whose checkpoints played
    config_data = dataset_tags(cfg)
    if tags.get("dataset") == config_data["dataset"]:  # the config's own data: its hash too
        tags |= config_data
    with tracker.run("evaluate", tags=tags):
        # the whole config (agent.temperature, env, human...), so two evaluations differ in the UI by
        # what differed; the short names first, as the table's columns
        played_seeds = (train_seeds(cfg) or [int(cfg.train.seed)]) if learned else []
        tracker.log_params(
            {
                "agents": ",".join(agents),
                "suites": str(list(cfg.evaluate.suites)),
                "games": cfg.evaluate.games,
                "train_seeds": ",".join(map(str, played_seeds)) or "-",
            }
        )
        tracker.log_config(OmegaConf.to_container(cfg, resolve=True))
        cached = cached_rows(cache) if cfg.evaluate.reuse else None
        if cached is not None:
            try:
                copy_results(cache, out)
                _name_sources(
                    out / "results.json", sources, evaluation_root(cfg), agent_settings(cfg, agents)
                )
            except BaseException:  # interrupted: no results.csv without its results.json
                _remove_outputs(out)
                raise
            print(
                f"evaluate: reusing {cache} (same agents, checkpoints, env and suites; evaluate.reuse=false replays)"
            )
        else:
            _play_suites(cfg, params, agents, out, shas)
            store(out, cache)
        # the same rows whether played or reused
        results = json.loads((out / "results.json").read_text())
        rows, summary = results["rows"], results.get("seed_summary", [])
        if cached is not None:
            for row in rows:
                _print_row(row)
            for row in summary:
                _print_summary(row)
            print(f"results: {out / 'results.csv'}")
        table = pd.DataFrame(rows)
        for row in rows:
            tracker.log_metrics(_row_metrics(_metric_prefix(row["agent"], row["suite"]), row))
        for row in (r for r in summary if r["train_seeds"]):  # learned agents' means over seeds
            prefix = _metric_prefix(row["agent"], row["suite"])
            tracker.log_metrics(  # under the agent's own name, with n_seeds
                _row_metrics(prefix, row) | {f"{prefix}.n_seeds": row["n_seeds"]}
            )
        if summary:
            tracker.log_table(pd.DataFrame(summary), "seed_summary_table.json")
            tracker.log_artifact(str(out / "seed_summary.csv"))
        tracker.log_table(table, "results_table.json")
        tracker.log_artifact(str(out / "results.csv"))
        tracker.log_artifact(str(out / "results.json"))
        tracker.log_artifact(str(out / "games.parquet"))
        if (out / "gifs").exists():
            tracker.log_artifact(str(out / "gifs"), artifact_path="gifs")
    latest = Path(cfg.paths.root) / cfg.paths.outputs / "evaluate" / "latest.json"
    atomic_write_text(latest, json.dumps({"run_dir": str(out.resolve())}))
    return {"run_dir": str(out), "results": rows, "seed_summary": summary}


def _row_metrics(prefix: str, row: dict) -> dict:
    """A results row as MLflow metrics under ``prefix``: the figures it has (only agents with lookahead
    have the lookahead rates; a missing or null figure is left out)."""
    keys = ["success_rate", "success_ci_low", "success_ci_high", "games", "human_collision_rate"]
    keys += ["timeout_rate", "loop_rate", "stall_rate", "mean_steps_to_success", "robot_bumps_per_game"]
    keys += [f"collision_{n}_rate" for n in COLLISION_CAUSES.values()]
    keys += [*PAIRED_KEYS, *LOOKAHEAD_KEYS]
    return {f"{prefix}.{key}": row[key] for key in keys if not is_missing(row.get(key))}


def _play_suites(cfg: DictConfig, params, agents: dict, out: Path, shas: dict[str, str]) -> list[dict]:
    """Every agent on every suite (the same games, the same human noise); writes results and GIFs.
    ``shas``: the learned agents' checkpoint hashes."""
    rows, examples, outcomes, games = [], {}, {}, []
    suites = []
    for k in cfg.evaluate.suites:
        try:
            suites.append(make_suite(params, int(k), int(cfg.evaluate.games), int(cfg.evaluate.seed)))
        except NoSolvableMapError as err:
            raise no_map_error("env", "evaluate.suites", err) from err
    played = _play_all(cfg, agents, suites, [int(k) for k in cfg.evaluate.suites], shas)
    for i, (k, suite) in enumerate(zip(cfg.evaluate.suites, suites, strict=True)):
        rollouts = {name: played[(name, i)][0] for name in agents}
        reference = rollouts.get("baseline")
        for name, rollout in rollouts.items():
            # AFBC against BC on the same games (with lookahead, against BC with lookahead), and an
            # agent with lookahead against the same policy without it, when those played (same seed)
            bc, plain = partners(name)
            loops = loop_flags(rollout)  # once, for the row, games.parquet and the GIFs
            stalls = stall_flags(rollout, loops)
            row = summarize(
                name,
                suite.name,
                rollout,
                reference if name != "baseline" else None,
                rollouts.get(bc) if bc else None,
                rollouts.get(plain) if plain else None,
                loops=loops,
                stalls=stalls,
            )
            row["n_obstacles"] = int(k)
            row.update(played[(name, i)][1])  # an agent with lookahead: how often it searched, replaced
            rows.append(row)
            examples[(name, suite.name)] = (suite, rollout, loops)
            outcomes[(name, suite.name)] = rollout.success
            games.append(_game_table(name, suite.name, rollout, loops, stalls))
            _print_row(row)
    summary = summary_rows(rows, outcomes) if train_seeds(cfg) else []
    for row in summary:
        _print_summary(row)
    # GIFs of the first training seed only: ten seeds' episodes would be ten times the GIFs. They are
    # written first and results.json last, so a run dir that has results.json has everything.
    first = (train_seeds(cfg) or [None])[0]
    shown = {key: example for key, example in examples.items() if split_seed(key[0])[1] in (None, first)}
    out.mkdir(parents=True, exist_ok=True)
    try:
        gifs = _write_gifs(out / "gifs", shown, int(cfg.evaluate.gifs))
        _write_games(out / "games.parquet", pd.concat(games, ignore_index=True))
        sources = _learned_sources(agents, shas)
        _write_results(out, cfg, results_table(rows), sources, summary, [g.name for g in gifs])
    except BaseException:  # interrupted: no results.csv or games.parquet of a run without results.json
        _remove_outputs(out)
        raise
    return rows


OUTPUTS = ("results.json", "results.csv", "seed_summary.csv", "games.parquet", "gifs")


def _remove_outputs(out: Path) -> None:
    """The files an evaluation writes into its run dir, removed (results.json first: it marks a run
    dir as complete)."""
    for name in OUTPUTS:
        path = out / name
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)


def results_table(rows: list[dict]) -> pd.DataFrame:
    """The rows under RESULTS_COLUMNS, in that order (a missing figure is an empty cell); a figure not
    among them (none, tests/evaluation/test_rollout.py checks) would follow, never be dropped."""
    extra = sorted({key for row in rows for key in row} - set(RESULTS_COLUMNS))
    return pd.DataFrame(rows).reindex(columns=[*RESULTS_COLUMNS, *extra])


def _play_all(
    cfg: DictConfig, agents: dict, suites: list, obstacles: list[int], shas: dict[str, str]
) -> dict:
    """Every agent on every suite: the plays stored before taken as they are (evaluate.reuse), the
    others played in ``evaluate.workers`` processes (guidepipe/evaluation/parallel.py) and stored."""
    folders = play_dirs(cfg, agents, obstacles, shas)
    played = {}
    if cfg.evaluate.reuse:
        played = {key: got for key, folder in folders.items() if (got := load_play(folder)) is not None}
    missing = [key for key in folders if key not in played]
    if played:
        print(f"evaluate: {len(played)} of {len(folders)} plays were played before; playing {len(missing)}")
    if missing:
        workers = worker_count(int(cfg.evaluate.workers), len(missing))
        new = play_all(agents, suites, workers, _play_shown, partial(_plays_shown, workers), keys=missing)
        for key in missing:  # in order: the same folders whatever order the workers finished in
            store_play(folders[key], *new[key])
        played |= new
    return played


@contextmanager
def _plays_shown(workers: int, plays: int) -> Iterator[Callable[[int], None]]:
    """A bar of the plays finished, on a terminal, for an evaluation in worker processes."""
    with plays_progress(Console()) as progress:
        task = progress.add_task(f"evaluate in {workers} workers", total=plays)
        yield lambda over: progress.update(task, completed=over)


def _play_shown(agent, suite, name: str):
    """``play`` with a progress bar on a terminal (an agent with lookahead can take minutes a suite)."""
    with step_progress(Console()) as progress:
        task = progress.add_task(f"{name} {suite.name}", total=suite.params.max_steps)
        games = len(suite.maps)

        def shown(state) -> None:
            over = int(state.done.sum())
            progress.update(task, advance=1, description=f"{name} {suite.name} ({over}/{games} games over)")

        return play(agent, suite, shown)


def _game_table(agent: str, suite: str, rollout, loops, stalls) -> pd.DataFrame:
    """Every game's outcome, for paired analyses of your own (games.parquet: one row per agent,
    suite and game; game i of a suite is the same map and human noise for every agent)."""
    return pd.DataFrame(
        {
            "agent": agent,
            "suite": suite,
            "game": range(rollout.success.size),
            "success": rollout.success,
            "human_collision": rollout.human_collision,
            "collision_cause": [COLLISION_CAUSES.get(int(c), "") for c in rollout.collision_cause],
            "timeout": rollout.timeout,
            "loop": loops,
            "stall": stalls,
            "steps": rollout.steps.astype("int64"),
            "robot_bumps": rollout.bumps.astype("int64"),
            "return": rollout.ret.astype("float64"),
        }
    )


def _write_games(path: Path, table: pd.DataFrame) -> None:
    atomic_write(path, lambda tmp: table.to_parquet(tmp, index=False))


def _metric_prefix(agent: str, suite: str) -> str:
    """``afbc-256+plan@seed1``, ``1-obs`` -> ``afbc-256_plan.seed1.1-obs`` (MLflow names take no '+' or '@')."""
    return f"{agent.replace('+', '_').replace(SEED_TAG, '.seed')}.{suite}"


def _print_summary(row: dict) -> None:
    """'   bc  1-obs: mean of 3 training seeds 92.3% [88.0, 95.5] (n=200 x 3)  seeds 91.5 92.0 93.5  vs bc ...'"""
    if not row["train_seeds"]:
        return  # baseline, oracle: their row above says it all
    seeds = " ".join(f"{100 * float(r):.1f}" for r in row["seed_success_rates"].split(","))
    print(
        f"{row['agent']:>13} {row['suite']:>6}: mean of {row['n_seeds']} training seeds "
        f"{100 * row['success_rate']:.1f}% [{100 * row['success_ci_low']:.1f}, {100 * row['success_ci_high']:.1f}] "
        f"(n={row['games']} x {row['n_seeds']})  seeds {seeds}{_vs(row, 'bc')}{_vs(row, 'plain')}"
    )


def _causes(row: dict) -> str:
    """' (random step 2.5, follow run 2.5, pull 0.5)': what walked the human into an obstacle, when any did."""
    if not row.get("human_collision_rate"):
        return ""
    parts = [(name, row.get(f"collision_{name}_rate", 0.0)) for name in COLLISION_CAUSES.values()]
    return " (" + ", ".join(f"{name.replace('_', ' ')} {100 * rate:.1f}" for name, rate in parts) + ")"


def _print_row(row: dict) -> None:
    steps = row["mean_steps_to_success"]  # NaN (or null from results.json) without a success
    steps = "-" if steps is None or steps != steps else f"{steps:.0f}"
    print(
        f"{row['agent']:>13} {row['suite']:>6}: success {format_rate(row)}  collision "
        f"{100 * row['human_collision_rate']:.1f}%{_causes(row)}  timeout {100 * row['timeout_rate']:.1f}%  "
        f"loops {100 * row['loop_rate']:.1f}%  stalls {100 * row['stall_rate']:.1f}%  steps to goal {steps}{_vs(row, 'bc')}{_vs(row, 'plain')}{_lookahead(row)}"
    )


def _lookahead(row: dict) -> str:
    """'  searched 4.1% replaced 2.3% of moves': what an agent with lookahead did, when it is one."""
    if is_missing(row.get("lookahead_replaced_rate")):
        return ""
    return (
        f"  searched {100 * row['lookahead_searched_rate']:.1f}% replaced "
        f"{100 * row['lookahead_replaced_rate']:.1f}% of moves"
    )


def _vs(row: dict, other: str) -> str:
    """'  vs bc +1.0 [-2.1, +4.0]': an AFBC agent's paired difference to BC, or (``plain``) an agent
    with lookahead's to the same policy without it, when that agent played too."""
    key = f"diff_vs_{other}"
    if is_missing(row.get(key)):
        return ""
    label = other
    if other == "bc" and split_name(split_seed(row["agent"])[0])[1]:
        label = "bc" + PLAN_SUFFIX  # an agent with lookahead is paired with BC with lookahead
    return f"  vs {label} {100 * row[key]:+.1f} [{100 * row[f'{key}_ci_low']:+.1f}, {100 * row[f'{key}_ci_high']:+.1f}]"


# 2: collision causes (collision_random_step_rate, ...); 3: AFBC paired with BC; 4: games.parquet;
# 5: a loop needs the robot itself to cycle (a robot pinned to an obstacle is a stall), stall_rate
def _learned_sources(agents: dict, shas: dict[str, str]) -> dict:
    """Checkpoint, its sha256 and training dataset of every learned agent, so results say what was
    evaluated (and a report can tell a checkpoint retrained since from the one that played)."""
    return {
        name: agent.source | ({"sha256": shas[name]} if name in shas else {})
        for name, agent in agents.items()
        if getattr(agent, "source", None)
    }


def _check_obstacle_slots(agents: dict, suites: list[int]) -> None:
    """World and egocentric checkpoints hold a fixed number of obstacle slots: refuse suites with
    more, naming the agent (the features failed mid-play, naming repr.max_obstacles, which evaluate
    does not apply to a checkpoint)."""
    for name, agent in agents.items():
        rep = getattr(getattr(agent, "agent", agent), "representation", None)  # a +plan agent wraps one
        if rep is None or "max_obstacles" not in rep.uses or max(suites) <= rep.options.max_obstacles:
            continue
        slots = rep.options.max_obstacles
        raise GuidepipeError(
            f"agent '{name}' ({agent.source.get('checkpoint', '?')}) plays {rep.name} features with "
            f"{slots} obstacle slots, and evaluate.suites={suites} has maps with {max(suites)} obstacles, "
            f"which it cannot see. Play suites of at most {slots} obstacles, or train it with "
            f"repr.max_obstacles={max(suites)} (preprocess makes those features)."
        )


def played_settings(cfg: DictConfig) -> dict:
    """The env and human values the games were played with (their presets' names say only where they
    started: `human.epsilon=0.4` is still `epsilon_follow`), the taut margin as the number it stands for."""
    from guidepipe.data.keys import resolved_human

    env = OmegaConf.to_container(cfg.env, resolve=True)
    env.pop("gamma", None)  # no discount in evaluation (a game's return is its rewards' sum): not played
    human = resolved_human(OmegaConf.to_container(cfg.human, resolve=True), cfg.env.step_size)
    return {"env_settings": env, "human_settings": human}


def _name_sources(path: Path, sources: dict, root: str, settings: dict) -> None:
    """Reused results name the checkpoints this run was given and its root: the same bytes may lie
    elsewhere (``+agent.checkpoints.bc=`` a copy) and come from another run's data folder, and
    results stored before the hashes, the root and the agent settings were recorded gain them
    without being played again."""
    results = json.loads(path.read_text())
    named = {"learned_agents": sources, "root": root, "agent_settings": settings}
    if any(results.get(key) != value for key, value in named.items()):
        atomic_write_text(path, json.dumps(results | named, indent=2))


def evaluation_root(cfg: DictConfig) -> str:
    """paths.root as an absolute path: the folder the checkpoint paths in results.json start from
    when relative, so a report made from another folder finds them."""
    return str(Path(cfg.paths.root).resolve())


def _write_results(
    out: Path, cfg: DictConfig, table: pd.DataFrame, sources: dict, summary: list[dict], gifs: list[str]
) -> None:
    """results.csv and results.json; with evaluate.train_seeds also seed_summary.csv (the mean over
    seeds per agent and suite), which results.json holds as ``seed_summary``. results.json names the
    run's GIFs, so a reader can tell a GIF that is missing from one never made, and its ``root``, which
    the learned agents' checkpoint paths start from when relative."""
    atomic_write_text(out / "results.csv", table.to_csv(index=False))
    payload = {
        "env": cfg.env.name,
        "human": cfg.human.name,
        **played_settings(cfg),
        # how the agents chose their moves (temperature, pull shield...), as the results' address holds it
        "agent_settings": agent_settings(cfg, table["agent"]),
        "games": int(cfg.evaluate.games),
        "seed": int(cfg.evaluate.seed),
        "root": evaluation_root(cfg),
        "learned_agents": sources,
        "gifs": gifs,
        "rows": json_records(table),
    }
    if summary:
        frame = pd.DataFrame(summary)
        atomic_write_text(out / "seed_summary.csv", frame.to_csv(index=False))
        payload["train_seeds"] = train_seeds(cfg)
        payload["seed_summary"] = json_records(frame)
    atomic_write_text(out / "results.json", json.dumps(payload, indent=2))
    print(f"results: {out / 'results.csv'}")


def json_records(table: pd.DataFrame) -> list[dict]:
    """The rows as JSON-able dicts with every figure as results.csv has it (pandas' to_json rounds to
    10 digits) and a missing one as None."""
    return table.astype(object).where(table.notna(), None).to_dict(orient="records")


def _write_gifs(folder: Path, examples: dict, per_kind: int) -> list[Path]:
    """GIFs of the first ``per_kind`` successes, collisions and loops of every agent on every suite,
    into ``folder`` as a whole (an interrupted run leaves no folder of some GIFs)."""
    if per_kind <= 0:
        return []
    from guidepipe.evaluation.gifs import episode_gif

    names = []
    with atomic_dir(folder) as tmp:
        for (name, suite_name), (suite, rollout, loops) in examples.items():
            for kind, flags in (
                ("success", rollout.success),
                ("collision", rollout.human_collision),
                ("loop", loops),
            ):
                for i in list(flags.nonzero()[0])[:per_kind]:
                    names.append(f"{name}-{suite_name}-{kind}-{i}.gif")
                    episode_gif(suite, rollout, int(i), tmp / names[-1])
    return [folder / name for name in names]
