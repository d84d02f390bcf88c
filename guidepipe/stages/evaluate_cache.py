"""evaluate's results cache: results are addressed by what they depend on (env, human, suites, agent
settings, the bytes of every learned agent's checkpoint), stored whole with a checksum of every file,
and reused only when every file of an entry is there as it was stored."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from guidepipe.data.atomic import atomic_dir
from guidepipe.data.keys import digest, resolved_human
from guidepipe.env.params import SIMULATOR_VERSION
from guidepipe.evaluation.agents import checkpoint_for
from guidepipe.evaluation.seeds import split_seed, with_train_seed
from guidepipe.files import atomic_copy, sha256
from guidepipe.stages.variants import split_name

# 6: one header whoever played, results.json names its GIFs; 7: checksums.json, pull-away collisions;
# 8: results.json holds figures as results.csv does (not rounded to 10 digits); 9: a loop is the robot's
# own 2-3 spots, not joint (robot, human) states
# (results.json's ``root`` and checkpoint ``sha256`` need none: reused results are given this run's)
RESULTS_VERSION = 9
CHECKSUMS = "checksums.json"  # sha256 of every other file of an entry, written last
SCRIPTED = ("baseline", "oracle")  # the agents that play without a checkpoint


def cache_dir(cfg: DictConfig, agents: dict, shas: dict[str, str]) -> Path:
    """Results are addressed by what they depend on: env, human, suites, agent settings and the
    bytes of every learned agent's checkpoint (``shas``, so a retrained agent is played again)."""
    sections = played_on(cfg)
    # reuse and workers change how results are got, not what they are; resolved, so that
    # evaluate.seed=${seed} is addressed by the seed it names, not by its text
    sections["evaluate"] = {
        k: v
        for k, v in OmegaConf.to_container(cfg.evaluate, resolve=True).items()
        if k not in ("reuse", "workers")
    }
    if not sections["evaluate"].get("train_seeds"):
        sections["evaluate"].pop("train_seeds", None)  # results from before the key existed stay valid
    sections["agent"] = {"names": list(agents), **agent_settings(cfg, agents)}
    sections["results_version"] = RESULTS_VERSION  # results made before a new column are played again
    sections["simulator"] = SIMULATOR_VERSION  # games played by older rules are played again
    if sections["evaluate"].get("train_seeds"):
        # 2: interval floors as if the seeds' games were independent; 3: every column has its mean
        sections["seed_stats"] = 3
    sections["checkpoints"] = {name: shas[name] for name in agents if name in shas}
    return Path(cfg.paths.root) / cfg.paths.outputs / "evaluate" / "cache" / digest(sections)


def played_on(cfg: DictConfig) -> dict:
    """The env and human the games are played on, as addresses hold them."""
    sections = {k: OmegaConf.to_container(cfg[k], resolve=True) for k in ("env", "human")}
    sections["human"] = resolved_human(sections["human"], cfg.env.step_size)
    sections["env"].pop("gamma", None)  # a game's return is the plain sum of its rewards: no discount
    return sections


def agent_settings(cfg: DictConfig, names) -> dict:
    """The agent section's settings that change how ``names`` play."""
    settings = {
        "greedy": cfg.agent.greedy,
        "temperature": cfg.agent.temperature,
        "loop_breaking": cfg.agent.loop_breaking,
    }
    if cfg.agent.pull_shield:  # off, it addresses nothing: results from before it existed stay found
        settings["pull_shield"] = True
    if any(split_name(split_seed(name)[0])[1] for name in names):
        # results 2: rows with lookahead carry diff_vs_plain; 3: and lookahead_searched/replaced_rate
        settings["plan"] = OmegaConf.to_container(cfg.agent.plan, resolve=True) | {"results": 3}
    return settings


def checkpoint_shas(cfg: DictConfig, names) -> dict[str, str]:
    """The sha256 of the checkpoint of every learned agent of ``names``, for the address of the
    results, those of the plays and results.json's ``learned_agents``: each file hashed once (bc
    and bc+plan play one)."""
    paths = {name: path for name in names if (path := _checkpoint_path(cfg, name)) is not None}
    hashed = {path: sha256(path) for path in set(paths.values())}
    return {name: hashed[path] for name, path in paths.items()}


def _checkpoint_path(cfg: DictConfig, name: str) -> Path | None:
    """The checkpoint learned agent ``name`` plays, when it is there (None for baseline, oracle)."""
    base, seed = split_seed(name)
    seeded = cfg if seed is None else with_train_seed(cfg, seed)
    path = checkpoint_for(seeded, base) if name not in SCRIPTED else None
    return path if path is not None and path.exists() else None


def cached_rows(cache: Path, say: Callable[[str], None] = print) -> list[dict] | None:
    """The rows of a cache entry; None if there is none, or it is unreadable or lacks one of its files
    (then it is replayed and rewritten: the cache holds derived results only), which ``say`` is told."""
    path = cache / "results.json"
    if not path.exists():
        return None
    try:
        results = json.loads(path.read_text())
        rows = results["rows"]
        rows[0]["success_rate"]
        files = [
            "results.csv",
            "games.parquet",
            *(["seed_summary.csv"] if results.get("seed_summary") else []),
        ]
        files += [f"gifs/{name}" for name in results["gifs"]]
    except (ValueError, KeyError, IndexError, TypeError) as err:
        say(f"note: cached results {path} are unreadable ({type(err).__name__}); playing the games again.")
        return None
    missing = [name for name in files if not (cache / name).is_file()]
    if missing:
        say(f"note: cached results {cache} lack {', '.join(missing[:3])}; playing the games again.")
        return None
    try:
        stored = json.loads((cache / CHECKSUMS).read_text())
    except (OSError, ValueError):
        stored = None
    changed = [
        n
        for n in ["results.json", *files]
        if not isinstance(stored, dict) or stored.get(n) != sha256(cache / n)
    ]
    if changed:  # edited, truncated or damaged since it was stored: derived results, so played again
        say(
            f"note: cached results {cache} changed since they were stored ({', '.join(changed[:3])}); "
            "playing the games again."
        )
        return None
    return rows


def copy_results(cache: Path, out: Path) -> None:
    """A cache entry into the run dir, results.json last (a run dir with results.json has everything)."""
    shutil.copytree(
        cache,
        out,
        dirs_exist_ok=True,
        ignore=lambda folder, names: ["results.json", CHECKSUMS] if folder == str(cache) else [],
    )
    atomic_copy(
        cache / "results.json", out / "results.json"
    )  # whole or absent: it marks the run dir complete


def store(out: Path, cache: Path) -> None:
    """Copy this run's results into the cache atomically (a cache entry that exists is complete)."""
    # an entry another run stored meanwhile is kept when it is whole (a reader may be copying it)
    with atomic_dir(
        cache, keep_existing=lambda entry: cached_rows(entry, say=lambda _note: None) is not None
    ) as tmp:
        for name in ("results.csv", "results.json", "games.parquet", "seed_summary.csv"):
            if (out / name).exists():  # seed_summary.csv: with evaluate.train_seeds only
                shutil.copy2(out / name, tmp / name)
        if (out / "gifs").exists():
            shutil.copytree(out / "gifs", tmp / "gifs")
        files = sorted(p.relative_to(tmp).as_posix() for p in tmp.rglob("*") if p.is_file())
        (tmp / CHECKSUMS).write_text(json.dumps({name: sha256(tmp / name) for name in files}, indent=1))
