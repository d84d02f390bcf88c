"""Per-agent, per-suite figures from rollouts (DESIGN.md section 7)."""

from __future__ import annotations

import math

import numpy as np

from guidepipe.env.human import COLLISION_CAUSES
from guidepipe.evaluation.rollout import Rollout
from guidepipe.evaluation.stats import is_policy_loop, is_stall, paired_difference, wilson_interval


def loop_flags(rollout: Rollout) -> np.ndarray:
    """Timed-out games whose robot cycles through 2-3 spots over its last steps."""
    flags = np.zeros(rollout.success.size, dtype=bool)
    for i in np.flatnonzero(rollout.timeout):
        end = int(rollout.steps[i]) + 1
        flags[i] = is_policy_loop(rollout.robot[:end, i])
    return flags


def stall_flags(rollout: Rollout, loops: np.ndarray) -> np.ndarray:
    """Timed-out games, not loops, whose robot stayed on one spot over its last steps."""
    flags = np.zeros(rollout.success.size, dtype=bool)
    for i in np.flatnonzero(rollout.timeout & ~loops):
        flags[i] = is_stall(rollout.robot[: int(rollout.steps[i]) + 1, i])
    return flags


def summarize(
    agent: str,
    suite: str,
    rollout: Rollout,
    reference: Rollout | None,
    bc: Rollout | None = None,
    plain: Rollout | None = None,
    loops: np.ndarray | None = None,
    stalls: np.ndarray | None = None,
) -> dict:
    """One results row: rates with 95% Wilson intervals, game count, paired difference to ``reference``
    (the baseline), for an AFBC agent to ``bc`` (does the filter beat plain imitation?) and, for an
    agent with lookahead, to ``plain``, the same policy without it (what does the lookahead add?)."""
    n = int(rollout.success.size)
    wins = int(rollout.success.sum())
    low, high = wilson_interval(wins, n)
    loops = loop_flags(rollout) if loops is None else loops  # the caller's, when it has them already
    stalls = stall_flags(rollout, loops) if stalls is None else stalls
    row = {
        "agent": agent,
        "suite": suite,
        "games": n,
        "successes": wins,
        "success_rate": wins / n,
        "success_ci_low": low,
        "success_ci_high": high,
        "human_collision_rate": float(rollout.human_collision.mean()),
        # why the human hit an obstacle: its random step, a follow run under way, or a new pull
        **{
            f"collision_{name}_rate": float((rollout.collision_cause == code).mean())
            for code, name in COLLISION_CAUSES.items()
        },
        "timeout_rate": float(rollout.timeout.mean()),
        "loop_rate": float(loops.mean()),
        "stall_rate": float(stalls.mean()),
        "mean_steps_to_success": float(rollout.steps[rollout.success].mean()) if wins else float("nan"),
        "robot_bumps_per_game": float(rollout.bumps.mean()),
        "mean_return": float(rollout.ret.mean()),
    }
    for other, played in (("baseline", reference), ("bc", bc), ("plain", plain)):
        if played is not None:
            row.update(
                zip(PAIRED_COLUMNS[other], paired_difference(rollout.success, played.success), strict=True)
            )
    return row


# The columns every results row has before its paired comparisons, in summarize's order.
ROW_KEYS = (
    "agent", "suite", "games", "successes", "success_rate", "success_ci_low", "success_ci_high",
    "human_collision_rate", *(f"collision_{name}_rate" for name in COLLISION_CAUSES.values()),
    "timeout_rate", "loop_rate", "stall_rate", "mean_steps_to_success", "robot_bumps_per_game", "mean_return",
)  # fmt: skip

# The paired comparisons of a results row: against whom -> (difference, interval low, high) keys.
# The baseline's keys are the oldest and keep their short interval names.
PAIRED_COLUMNS = {
    "baseline": ("diff_vs_baseline", "diff_ci_low", "diff_ci_high"),
    "bc": ("diff_vs_bc", "diff_vs_bc_ci_low", "diff_vs_bc_ci_high"),
    "plain": ("diff_vs_plain", "diff_vs_plain_ci_low", "diff_vs_plain_ci_high"),
}


def is_missing(value) -> bool:
    """No value here: None (null in results.json) or NaN (an empty cell of a table)."""
    return value is None or (isinstance(value, float) and math.isnan(value))


def format_rate(row: dict) -> str:
    """'86.0% [80.5, 90.1] (n=200)': a rate never travels without its interval and game count."""
    return (
        f"{100 * row['success_rate']:.1f}% [{100 * row['success_ci_low']:.1f}, "
        f"{100 * row['success_ci_high']:.1f}] (n={row['games']})"
    )
