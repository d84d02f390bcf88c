"""Learned agents over several training seeds (``evaluate.train_seeds``).

One checkpoint per agent says little about AFBC against BC here: retraining with another
``train.seed`` moves an agent by about as much as the filter does (README). With
``evaluate.train_seeds=[0,1,2]`` every learned agent plays once per seed's checkpoint, as
``bc@seed1``, and a summary row per agent and suite gives the mean over seeds, with intervals
that count both the games and the training seeds as samples (``stats.seed_bootstrap``).
"""

from __future__ import annotations

import numpy as np
from omegaconf import DictConfig, OmegaConf, open_dict

from guidepipe.env.human import COLLISION_CAUSES
from guidepipe.evaluation.metrics import PAIRED_COLUMNS, is_missing
from guidepipe.evaluation.stats import seed_bootstrap
from guidepipe.stages.variants import PLAN_SUFFIX, split_name

SEED_TAG = "@seed"
MEAN_KEYS = (
    "human_collision_rate", *(f"collision_{cause}_rate" for cause in COLLISION_CAUSES.values()),
    "timeout_rate", "loop_rate", "stall_rate", "robot_bumps_per_game", "mean_return",
)  # fmt: skip
# means over the seeds where every seed's row has them (agents with lookahead)
OPTIONAL_MEAN_KEYS = ("lookahead_searched_rate", "lookahead_replaced_rate")


def tagged(name: str, seed: int | None) -> str:
    """``bc`` and 1 -> ``bc@seed1``; no seed -> the name unchanged."""
    return name if seed is None else f"{name}{SEED_TAG}{seed}"


def split_seed(name: str) -> tuple[str, int | None]:
    """``afbc-256+plan@seed2`` -> (``afbc-256+plan``, 2); an untagged name -> (name, None)."""
    base, sep, seed = str(name).partition(SEED_TAG)
    return (base, int(seed)) if sep and seed.isdigit() else (str(name), None)


def train_seeds(cfg: DictConfig) -> list[int]:
    """``evaluate.train_seeds`` as ints; empty: the checkpoint of ``train.seed`` only."""
    return [int(s) for s in cfg.evaluate.get("train_seeds") or []]


def with_train_seed(cfg: DictConfig, seed: int) -> DictConfig:
    """A copy of ``cfg`` whose train.seed is ``seed`` (the checkpoint ``train train.seed=S`` made)."""
    variant = OmegaConf.create(OmegaConf.to_container(cfg, resolve=False))
    OmegaConf.set_struct(variant, True)
    with open_dict(variant):
        variant.train.seed = int(seed)
    return variant


def partners(name: str) -> tuple[str | None, str | None]:
    """Names of the agents ``name`` is paired with on the same games: BC for an AFBC agent (BC with
    lookahead for one with lookahead), and the same policy without lookahead; both of its seed."""
    full, seed = split_seed(name)
    base, planned = split_name(full)
    bc = tagged("bc" + (PLAN_SUFFIX if planned else ""), seed) if base.startswith("afbc") else None
    plain = tagged(base, seed) if planned else None
    return bc, plain


def summary_rows(rows: list[dict], outcomes: dict[tuple[str, str], np.ndarray]) -> list[dict]:
    """One row per agent and suite: the mean over its training seeds.

    ``rows`` are the per-checkpoint rows; ``outcomes[(name, suite)]`` each game's success. Agents
    without seeds (baseline, oracle, a named checkpoint) keep their one row.
    """
    groups: dict[tuple[str, str], list[dict]] = {}
    for row in rows:
        groups.setdefault((split_seed(row["agent"])[0], row["suite"]), []).append(row)
    matrix = {
        key: np.stack([outcomes[(r["agent"], key[1])] for r in members]) for key, members in groups.items()
    }
    summary = []
    for (agent, suite), members in groups.items():
        seeds = [split_seed(r["agent"])[1] for r in members]
        if seeds == [None]:  # baseline, oracle, a named checkpoint: its own row, its own intervals
            summary.append({**members[0], "n_seeds": 1, "train_seeds": "", "seed_success_rates": ""})
            continue
        success = matrix[(agent, suite)]
        games = success.shape[1]
        mean, low, high = seed_bootstrap(success)
        row = {
            "agent": agent,
            "suite": suite,
            "n_obstacles": members[0].get("n_obstacles"),
            "games": games,
            # ``games`` and the rates are per seed; these two count every seed's games
            "successes_all_seeds": int(success.sum()),
            "games_all_seeds": int(success.size),
            "n_seeds": len(members),
            "train_seeds": ",".join(str(s) for s in seeds if s is not None),
            "seed_success_rates": ",".join(f"{r['success_rate']:.4f}" for r in members),
            "success_rate": mean,
            "success_ci_low": low,
            "success_ci_high": high,
            **{k: float(np.mean([r[k] for r in members])) for k in MEAN_KEYS},
            "mean_steps_to_success": _mean_present(r.get("mean_steps_to_success") for r in members),
            **{
                k: float(np.mean([r[k] for r in members]))
                for k in OPTIONAL_MEAN_KEYS
                if all(k in r for r in members)
            },
        }
        bc, plain = partners(tagged(agent, seeds[0]))
        for kind, other in (("baseline", "baseline"), ("bc", bc), ("plain", plain)):
            other = other and split_seed(other)[0]
            if other and other != agent and (other, suite) in matrix:
                row.update(
                    zip(PAIRED_COLUMNS[kind], seed_bootstrap(success, matrix[(other, suite)]), strict=True)
                )
        summary.append(row)
    return summary


def _mean_present(values) -> float:
    present = [v for v in values if not is_missing(v)]
    return float(np.mean(present)) if present else float("nan")
