"""Report figures. matplotlib is imported here only, with the non-interactive Agg backend."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def accuracy_curves(
    groups: dict[str, list[list[dict]]], path: Path, title: str, key: str = "train_acc"
) -> Path:
    """Accuracy per epoch for each named group of training runs (the paper's Figures 2 and 3): one
    run as its curve; several (training seeds) as their mean with the band from lowest to highest."""
    fig, ax = plt.subplots(figsize=(6, 3.6))
    draw_curves(ax, groups, key)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))  # epochs: no 0.96, 0.98, ... ticks
    ax.set_xlabel("epoch")
    ax.set_ylabel("accuracy (%)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)


def draw_curves(ax, groups: dict[str, list[list[dict]]], key: str = "train_acc") -> None:
    """The curves of ``accuracy_curves`` on ``ax``. Both curves have markers: a one-epoch run is a
    single point, and the dashed validation line without one was not drawn at all."""
    for name, histories in groups.items():
        label = name if len(histories) == 1 else f"{name} ({len(histories)} seeds)"
        for metric, style, marker in ((key, "-", "o"), ("val_acc", "--", "s")):
            if metric == "val_acc" and (key != "train_acc" or "val_acc" not in histories[0][0]):
                continue
            epochs, low, mean, high = _spread(histories, metric)
            (line,) = ax.plot(epochs, mean, ls=style, marker=marker, ms=3, label=f"{label} {metric}")
            if len(histories) > 1:
                ax.fill_between(epochs, low, high, color=line.get_color(), alpha=0.15, lw=0)


def _spread(histories: list[list[dict]], metric: str) -> tuple[list[int], list, list, list]:
    """Per epoch, over the runs that reached it: lowest, mean and highest ``metric`` in %."""
    by_epoch: dict[int, list[float]] = {}
    for history in histories:
        for h in history:
            by_epoch.setdefault(int(h["epoch"]), []).append(100 * h[metric])
    epochs = sorted(by_epoch)
    values = [by_epoch[e] for e in epochs]
    return epochs, [min(v) for v in values], [sum(v) / len(v) for v in values], [max(v) for v in values]


def _games_per_point(rows: list[dict]) -> str:
    """``n=200 games per point``; with training seeds, what the seeded (learned) agents' points hold
    beside the baseline's and oracle's one play each."""
    games = "/".join(map(str, sorted({int(r["games"]) for r in rows})))
    seeds = sorted({int(r.get("n_seeds") or 1) for r in rows})
    if seeds == [1]:
        return f"n={games} games per point"
    counts = "/".join(map(str, (s for s in seeds if s > 1)))
    if seeds[0] > 1:  # every agent played over seeds
        return f"n={games} x {counts} training seeds games per point"
    return f"n={games} games per point, x {counts} training seeds for the learned agents"


def success_vs_obstacles(rows: list[dict], path: Path) -> Path:
    """Success rate with its 95% Wilson interval against obstacle count, one line per agent."""
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for agent in dict.fromkeys(r["agent"] for r in rows):
        mine = sorted((r for r in rows if r["agent"] == agent), key=lambda r: r["n_obstacles"])
        x = [r["n_obstacles"] for r in mine]
        y = [100 * r["success_rate"] for r in mine]
        err = [  # at least 0: a results file may hold a bound a rounding below or above its rate
            [max(0.0, 100 * (r["success_rate"] - r["success_ci_low"])) for r in mine],
            [max(0.0, 100 * (r["success_ci_high"] - r["success_rate"])) for r in mine],
        ]
        ax.errorbar(x, y, yerr=err, marker="o", capsize=3, label=agent)
    ax.set_xlabel(f"obstacles ({_games_per_point(rows)})")
    ax.set_ylabel("success (%) with 95% CI")
    ax.set_xticks(sorted({r["n_obstacles"] for r in rows}))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)
