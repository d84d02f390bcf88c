"""Success-rate statistics: Wilson intervals and the paired difference between two agents."""

from __future__ import annotations

import math

import numpy as np

Z95 = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """95% Wilson score interval for a binomial proportion (well behaved at 0% and 100%)."""
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # rounding left 100% with an upper bound of 0.9999999999999999: the interval always holds p
    return (min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half)))


def paired_difference(a: np.ndarray, b: np.ndarray, z: float = Z95) -> tuple[float, float, float]:
    """Difference of success rates ``mean(a) - mean(b)`` on the same games, with Newcombe's
    interval for paired proportions (method 10: Wilson intervals plus the phi correlation)."""
    a = np.asarray(a, dtype=bool)
    b = np.asarray(b, dtype=bool)
    both, only_a, only_b = int(np.sum(a & b)), int(np.sum(a & ~b)), int(np.sum(~a & b))
    return paired_difference_of_counts(both, only_a, only_b, a.size - both - only_a - only_b, z)


def paired_difference_of_counts(
    both: float, only_a: float, only_b: float, neither: float, z: float = Z95
) -> tuple[float, float, float]:
    """``paired_difference`` from the 2x2 table of outcomes (counts may be averages over tables)."""
    n = both + only_a + only_b + neither
    if n <= 0:
        return (0.0, -1.0, 1.0)
    p1, p2 = (both + only_a) / n, (both + only_b) / n
    l1, u1 = wilson_interval(both + only_a, n, z)
    l2, u2 = wilson_interval(both + only_b, n, z)
    denom = (both + only_a) * (only_b + neither) * (both + only_b) * (only_a + neither)
    # Newcombe's correlation with his continuity correction (method 10 as published): without it, two
    # agents that agree on every game get phi = 1 and an interval as wide as the Wilson interval's
    # asymmetry, zero at 50% success.
    association = both * neither - only_a * only_b
    corrected = association - n / 2 if association > n / 2 else min(association, 0.0)
    phi = corrected / math.sqrt(denom) if denom > 0 else 0.0
    delta = p1 - p2
    lower = delta - math.sqrt(max((p1 - l1) ** 2 - 2 * phi * (p1 - l1) * (u2 - p2) + (u2 - p2) ** 2, 0.0))
    upper = delta + math.sqrt(max((u1 - p1) ** 2 - 2 * phi * (u1 - p1) * (p2 - l2) + (p2 - l2) ** 2, 0.0))
    return (delta, max(-1.0, lower), min(1.0, upper))


SPOT_TOLERANCE = 0.5  # positions this close are one spot (a robot step is several units; drags move less)


def _spots(robot: np.ndarray, tolerance: float = SPOT_TOLERANCE) -> np.ndarray:
    """A spot label per position: each position joins the first spot within ``tolerance`` (per axis)
    of that spot's first position, else starts a new one. Rounding split one place into two where a
    drag moved the robot by a tenth of a unit."""
    centres: list[np.ndarray] = []
    labels = np.empty(len(robot), dtype=np.int64)
    for i, point in enumerate(robot):
        near = next((k for k, c in enumerate(centres) if np.all(np.abs(point - c) <= tolerance)), None)
        if near is None:
            near = len(centres)
            centres.append(point)
        labels[i] = near
    return labels


def _returns(labels: np.ndarray) -> int:
    """How often the robot stepped back onto a spot it had left."""
    seen, count = {int(labels[0])}, 0
    for previous, label in zip(labels[:-1], labels[1:], strict=True):
        if label != previous and int(label) in seen:
            count += 1
        seen.add(int(label))
    return count


def is_policy_loop(
    robot: np.ndarray, window: int = 40, max_states: int = 3, coverage: float = 0.8, returns: int = 2
) -> bool:
    """True if over the last ``window`` steps the robot keeps revisiting 2-3 spots (the paper's
    failure mode: the agent's actions make 2 or 3 states repeat).

    ``robot`` is its (T,2) trajectory. The ``max_states`` most visited spots must cover ``coverage``
    of the window, the robot must step back onto a spot it had left ``returns`` times or more, and no
    one spot may hold ``coverage`` of the window alone (that is a stall, ``is_stall``). A walk that
    makes progress, however slowly and with whatever pauses, never steps back. The robot's spots,
    not joint (robot, human) states: a human's single step on a slack leash split a robot's
    back-and-forth against a wall into a dozen joint states, and the game counted as neither loop
    nor stall.
    """
    if len(robot) < window:
        return False
    labels = _spots(robot[-window:])
    top = np.sort(np.bincount(labels))[::-1][:max_states]
    cycles = top.sum() >= coverage * window and _returns(labels) >= returns
    return bool(cycles and top[0] < coverage * window)


def is_stall(robot: np.ndarray, window: int = 40, coverage: float = 0.8) -> bool:
    """True if the robot spent ``coverage`` of the last ``window`` steps on one spot: stuck (against
    an obstacle or a wall, or waiting), not cycling."""
    if len(robot) < window:
        return False
    return bool(np.bincount(_spots(robot[-window:])).max() >= coverage * window)


def seed_bootstrap(
    a: np.ndarray, b: np.ndarray | None = None, draws: int = 2000, seed: int = 0
) -> tuple[float, float, float]:
    """Mean success of ``a`` (training seeds x games), or ``mean(a) - mean(b)`` for ``b`` (its own
    seeds x the same games), with a 95% percentile interval from resampling both factors.

    Games are resampled once per draw and shared by ``a`` and ``b`` (they played the same games);
    each agent's training seeds are resampled on their own (independent training runs). This is
    Owen's pigeonhole bootstrap for crossed factors (2007), slightly conservative. With one seed
    each it is a paired bootstrap over games. The interval is widened, where narrower, to the
    Wilson interval of all seeds' games taken as independent games (``b`` given: Newcombe's paired
    interval of the averaged 2x2 table, as many times over as the fewer seeds), which with one seed
    is the single checkpoint's interval. Deterministic: ``seed`` fixes the draws.
    """
    a = np.atleast_2d(np.asarray(a, dtype=float))
    games = a.shape[1]
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, games, size=(draws, games))
    draw_a = _resampled_means(a, picks, rng)
    estimate = float(a.mean())
    if b is not None:
        b = np.atleast_2d(np.asarray(b, dtype=float))
        if b.shape[1] != games:
            raise ValueError(f"a and b must have played the same games ({games} and {b.shape[1]})")
        draw_a = draw_a - _resampled_means(b, picks, rng)
        estimate -= float(b.mean())
    low, high = np.quantile(draw_a, [0.025, 0.975])
    # Never narrower than if every seed's games were independent games: where all seeds and games
    # agree, the bootstrap alone would claim certainty (a zero-width interval) it does not have.
    if b is None:
        floor = wilson_interval(estimate * a.size, a.size)
    else:  # Newcombe's interval of the 2x2 table averaged over the seed pairings, min(seeds) times over
        both, only_a = (a @ b.T).mean(), (a @ (1 - b).T).mean()
        only_b, neither = ((1 - a) @ b.T).mean(), ((1 - a) @ (1 - b).T).mean()
        times = min(a.shape[0], b.shape[0])
        floor = paired_difference_of_counts(times * both, times * only_a, times * only_b, times * neither)[1:]
    return (estimate, min(float(low), floor[0]), max(float(high), floor[1]))


def _resampled_means(m: np.ndarray, picks: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Per draw: the mean of ``m`` over resampled rows (seeds) and the columns ``picks`` names."""
    draws, seeds = picks.shape[0], m.shape[0]
    counts = np.zeros((draws, seeds))
    np.add.at(counts, (np.arange(draws)[:, None], rng.integers(0, seeds, size=(draws, seeds))), 1.0)
    per_game = counts @ m / seeds  # (draws, games): each game's mean over the resampled seeds
    return np.take_along_axis(per_game, picks, axis=1).mean(axis=1)
