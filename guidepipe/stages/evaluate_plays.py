"""evaluate's plays cache: each play (one agent on one suite) is kept by what decides its games, so
an evaluation of another set of agents plays only the agents it has not played on those suites.

A play is addressed by the env and human, the suite (obstacles, games, seed), the agent's name and
settings and, for a learned agent, the bytes of its checkpoint. It is stored as its games (the
rollout's arrays) and the agent's statistics, with the sha256 of each file; the results, GIFs and
comparisons are derived from the plays again, so they are the same as when all were played.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from guidepipe.data.atomic import atomic_dir
from guidepipe.data.keys import digest
from guidepipe.env.params import SIMULATOR_VERSION
from guidepipe.evaluation.rollout import Rollout
from guidepipe.files import sha256
from guidepipe.stages.evaluate_cache import SCRIPTED, agent_settings, played_on

PLAYS_VERSION = 1
FILES = ("rollout.npz", "statistics.json")
CHECKSUMS = "checksums.json"


def play_dirs(
    cfg: DictConfig, names, obstacles: list[int], shas: dict[str, str]
) -> dict[tuple[str, int], Path]:
    """Where the play of each agent of ``names`` on each suite (by index into ``obstacles``, the
    suites' obstacle counts) of this config is kept; ``shas``: the learned agents' checkpoint hashes."""
    folder = Path(cfg.paths.root) / cfg.paths.outputs / "evaluate" / "plays"
    games = played_on(cfg) | {"simulator": SIMULATOR_VERSION, "plays_version": PLAYS_VERSION}
    suite = {"games": int(cfg.evaluate.games), "seed": int(cfg.evaluate.seed)}
    agents = {name: {"name": name, **_settings_read(cfg, name, shas)} for name in names}
    return {
        (name, i): folder / digest(games | {"suite": suite | {"obstacles": k}, "agent": agents[name]})
        for i, k in enumerate(obstacles)
        for name in names
    }


def _settings_read(cfg: DictConfig, name: str, shas: dict[str, str]) -> dict:
    """What decides how agent ``name`` plays beyond the games: nothing for the baseline and the
    scripted expert (they read no agent setting), the agent settings and checkpoint bytes for a
    learned one."""
    if name in SCRIPTED:
        return {}
    return {**agent_settings(cfg, [name]), "checkpoint": shas.get(name)}


def load_play(folder: Path) -> tuple[Rollout, dict] | None:
    """A stored play; None if there is none, or one of its files is missing or changed since stored."""
    if not (folder / CHECKSUMS).is_file():
        return None
    try:
        stored = json.loads((folder / CHECKSUMS).read_text())
        if not isinstance(stored, dict) or any(
            not (folder / n).is_file() or stored.get(n) != sha256(folder / n) for n in FILES
        ):
            raise ValueError("a file changed since it was stored")
        with np.load(folder / "rollout.npz") as arrays:
            rollout = Rollout(**{field: arrays[field] for field in Rollout.__dataclass_fields__})
        statistics = json.loads((folder / "statistics.json").read_text())
    except (OSError, ValueError, KeyError, TypeError) as err:
        print(f"note: the stored play {folder} is unusable ({err}); playing it again.")
        return None
    return rollout, statistics


def store_play(folder: Path, rollout: Rollout, statistics: dict) -> None:
    """Keep a play atomically (a play folder that exists is complete)."""
    with atomic_dir(folder) as tmp:
        arrays = {field: getattr(rollout, field) for field in Rollout.__dataclass_fields__}
        np.savez_compressed(tmp / "rollout.npz", **arrays)
        (tmp / "statistics.json").write_text(json.dumps(statistics, sort_keys=True))
        (tmp / CHECKSUMS).write_text(json.dumps({n: sha256(tmp / n) for n in FILES}, indent=1))
