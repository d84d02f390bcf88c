"""evaluate: every agent plays the same suites of games; rates with intervals, to files and MLflow."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from guidepipe.config import env_params
from guidepipe.data.atomic import atomic_dir
from guidepipe.data.keys import digest
from guidepipe.env.human import COLLISION_CAUSES
from guidepipe.evaluation.agents import build_agents, checkpoint_for
from guidepipe.evaluation.metrics import format_rate, is_missing, loop_flags, summarize
from guidepipe.evaluation.rollout import make_suite, play
from guidepipe.files import atomic_write_text, run_dir
from guidepipe.stages.variants import PLAN_SUFFIX, split_name

PAIRED_KEYS = ("diff_vs_baseline", "diff_vs_bc", "diff_vs_plain")  # logged to MLflow where present
LOOKAHEAD_KEYS = ("lookahead_searched_rate", "lookahead_replaced_rate")  # agents with lookahead only


def run(cfg: DictConfig, tracker, out_dir: Path | None = None) -> dict:
    params = env_params(cfg.env, cfg.human)
    agents = build_agents(cfg, params)
    out = out_dir or run_dir(cfg, "evaluate")
    cache = _cache_dir(cfg, agents)
    with tracker.run("evaluate", tags={"stage": "evaluate", "env": cfg.env.name, "human": cfg.human.name}):
        tracker.log_params(
            {
                "agents": ",".join(agents),
                "suites": str(list(cfg.evaluate.suites)),
                "games": cfg.evaluate.games,
                "seed": cfg.evaluate.seed,
            }
        )
        cached = _cached_rows(cache) if cfg.evaluate.reuse else None
        if cached is not None:
            shutil.copytree(cache, out, dirs_exist_ok=True)
            rows = cached
            print(
                f"evaluate: reusing {cache} (same agents, checkpoints, env and suites; evaluate.reuse=false replays)"
            )
            for row in rows:
                _print_row(row)
        else:
            _play_suites(cfg, params, agents, out)
            _store(out, cache)
            rows = json.loads((out / "results.json").read_text())["rows"]  # the same rows as a reuse gives
        table = pd.DataFrame(rows)
        for row in rows:
            prefix = f"{row['agent'].replace('+', '_')}.{row['suite']}"  # MLflow names take no '+'
            tracker.log_metrics(
                {
                    f"{prefix}.success_rate": row["success_rate"],
                    f"{prefix}.success_ci_low": row["success_ci_low"],
                    f"{prefix}.success_ci_high": row["success_ci_high"],
                    f"{prefix}.human_collision_rate": row["human_collision_rate"],
                    **{
                        f"{prefix}.collision_{n}_rate": row[f"collision_{n}_rate"]
                        for n in COLLISION_CAUSES.values()
                    },
                    f"{prefix}.loop_rate": row["loop_rate"],
                    **{
                        f"{prefix}.{key}": row[key]
                        for key in (*PAIRED_KEYS, *LOOKAHEAD_KEYS)
                        if not is_missing(row.get(key))
                    },
                }
            )
        tracker.log_table(table, "results_table.json")
        tracker.log_artifact(str(out / "results.csv"))
        tracker.log_artifact(str(out / "results.json"))
        if (out / "gifs").exists():
            tracker.log_artifact(str(out / "gifs"), artifact_path="gifs")
    latest = Path(cfg.paths.root) / cfg.paths.outputs / "evaluate" / "latest.json"
    atomic_write_text(latest, json.dumps({"run_dir": str(out.resolve())}))
    return {"run_dir": str(out), "results": rows}


def _play_suites(cfg: DictConfig, params, agents: dict, out: Path) -> list[dict]:
    """Every agent on every suite (the same games, the same human noise); writes results and GIFs."""
    rows, examples = [], {}
    for k in cfg.evaluate.suites:
        suite = make_suite(params, int(k), int(cfg.evaluate.games), int(cfg.evaluate.seed))
        rollouts = {name: play(agent, suite) for name, agent in agents.items()}
        reference = rollouts.get("baseline")
        for name, rollout in rollouts.items():
            base, planned = split_name(name)
            # AFBC against BC on the same games (with lookahead, against BC with lookahead), and an
            # agent with lookahead against the same policy without it, when those played
            paired_bc = (
                rollouts.get("bc" + PLAN_SUFFIX if planned else "bc") if base.startswith("afbc") else None
            )
            plain = rollouts.get(base) if planned else None
            row = summarize(
                name, suite.name, rollout, reference if name != "baseline" else None, paired_bc, plain
            )
            row["n_obstacles"] = int(k)
            # an agent with lookahead: how often it searched and replaced moves (this suite, until its next reset)
            if hasattr(agents[name], "statistics"):
                row.update(agents[name].statistics())
            rows.append(row)
            examples[(name, suite.name)] = (suite, rollout, loop_flags(rollout))
            _print_row(row)
    _write_results(out, cfg, pd.DataFrame(rows), _learned_sources(agents))
    _write_gifs(out / "gifs", examples, int(cfg.evaluate.gifs))
    return rows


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
        f"loops {100 * row['loop_rate']:.1f}%  steps to goal {steps}{_vs(row, 'bc')}{_vs(row, 'plain')}{_lookahead(row)}"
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
    return f"  vs {other} {100 * row[key]:+.1f} [{100 * row[f'{key}_ci_low']:+.1f}, {100 * row[f'{key}_ci_high']:+.1f}]"


RESULTS_VERSION = 3  # 2: collision causes (collision_random_step_rate, ...); 3: AFBC paired with BC


def _cache_dir(cfg: DictConfig, agents: dict) -> Path:
    """Results are addressed by what they depend on: env, human, suites, agent settings and the
    bytes of every learned agent's checkpoint (so a retrained agent is played again)."""
    sections = {k: OmegaConf.to_container(cfg[k], resolve=True) for k in ("env", "human")}
    sections["evaluate"] = {k: v for k, v in OmegaConf.to_container(cfg.evaluate).items() if k != "reuse"}
    sections["agent"] = {
        "names": list(agents),
        "greedy": cfg.agent.greedy,
        "temperature": cfg.agent.temperature,
        "loop_breaking": cfg.agent.loop_breaking,
    }
    if any(split_name(name)[1] for name in agents):
        # results 2: rows with lookahead carry diff_vs_plain; 3: and lookahead_searched/replaced_rate
        sections["agent"]["plan"] = OmegaConf.to_container(cfg.agent.plan) | {"results": 3}
    sections["results_version"] = RESULTS_VERSION  # results made before a new column are played again
    sections["checkpoints"] = {}
    for name in agents:
        path = checkpoint_for(cfg, name) if name not in ("baseline", "oracle") else None
        if path is not None and path.exists():
            sections["checkpoints"][name] = hashlib.sha256(path.read_bytes()).hexdigest()
    return Path(cfg.paths.root) / cfg.paths.outputs / "evaluate" / "cache" / digest(sections)


def _cached_rows(cache: Path) -> list[dict] | None:
    """The rows of a cache entry; None if there is none, or it is unreadable (then it is replayed
    and rewritten: the cache holds derived results only)."""
    path = cache / "results.json"
    if not path.exists():
        return None
    try:
        rows = json.loads(path.read_text())["rows"]
        rows[0]["success_rate"]
    except (ValueError, KeyError, IndexError, TypeError) as err:
        print(f"note: cached results {path} are unreadable ({type(err).__name__}); playing the games again.")
        return None
    return rows


def _store(out: Path, cache: Path) -> None:
    """Copy this run's results into the cache atomically (a cache entry that exists is complete)."""
    with atomic_dir(cache) as tmp:
        for name in ("results.csv", "results.json"):
            shutil.copy2(out / name, tmp / name)
        if (out / "gifs").exists():
            shutil.copytree(out / "gifs", tmp / "gifs")


def _learned_sources(agents: dict) -> dict:
    """Checkpoint and training dataset of every learned agent, so results say what was evaluated."""
    return {name: agent.source for name, agent in agents.items() if getattr(agent, "source", None)}


def _write_results(out: Path, cfg: DictConfig, table: pd.DataFrame, sources: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "results.csv", table.to_csv(index=False))
    payload = {
        "env": cfg.env.name,
        "human": cfg.human.name,
        "games": int(cfg.evaluate.games),
        "seed": int(cfg.evaluate.seed),
        "learned_agents": sources,
        "rows": json.loads(table.to_json(orient="records")),
    }
    atomic_write_text(out / "results.json", json.dumps(payload, indent=2))
    print(f"results: {out / 'results.csv'}")


def _write_gifs(folder: Path, examples: dict, per_kind: int) -> list[Path]:
    """GIFs of the first ``per_kind`` successes, collisions and loops of every agent on every suite."""
    if per_kind <= 0:
        return []
    from guidepipe.evaluation.gifs import episode_gif

    written = []
    for (name, suite_name), (suite, rollout, loops) in examples.items():
        for kind, flags in (
            ("success", rollout.success),
            ("collision", rollout.human_collision),
            ("loop", loops),
        ):
            for i in list(flags.nonzero()[0])[:per_kind]:
                path = folder / f"{name}-{suite_name}-{kind}-{i}.gif"
                episode_gif(suite, rollout, int(i), path)
                written.append(path)
    return written
