"""Report tables as plain rows, rendered to markdown and HTML. No plotting, no I/O."""

from __future__ import annotations

import html
import math

from guidepipe.env.human import COLLISION_CAUSES
from guidepipe.evaluation.metrics import PAIRED_COLUMNS, is_missing

# The paper's Table 1: success rate (%) over 200 games per agent.
PAPER_TABLE1 = {
    "0-obs": {"baseline": 99, "bc": 74, "afbc": 83},
    "1-obs": {"baseline": 86, "bc": 64, "afbc": 69},
}


def rate_cell(row: dict | None) -> str:
    """'86.0 [80.5, 90.1] n=200', or a dash when the agent did not play that suite."""
    if row is None:
        return "-"
    seeds = row.get("n_seeds") or 1
    return (
        f"{100 * row['success_rate']:.1f} [{100 * row['success_ci_low']:.1f}, "
        f"{100 * row['success_ci_high']:.1f}] n={row['games']}"
        + (f" x {seeds} seeds" if seeds > 1 else "")  # a mean over training seeds (seed_summary)
    )


def table1(rows: list[dict]) -> tuple[list[str], list[list[str]]]:
    """The paper's Table 1 beside ours: one line per suite of the paper, paper % then ours."""
    agents = list(dict.fromkeys(r["agent"] for r in rows))
    header = ["suite", "paper baseline", "paper BC", "paper AFBC", *[f"ours {a}" for a in agents]]
    body = []
    for suite, paper in PAPER_TABLE1.items():
        found = {r["agent"]: r for r in rows if r["suite"] == suite}
        if not found:
            continue
        body.append(
            [
                suite,
                f"{paper['baseline']}",
                f"{paper['bc']}",
                f"{paper['afbc']}",
                *[rate_cell(found.get(a)) for a in agents],
            ]
        )
    return header, body


def _pct(value) -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{100 * value:.1f}"


def full_table(rows: list[dict]) -> tuple[list[str], list[list[str]]]:
    """Every agent and suite with all figures, and the paired differences against the baseline and
    (AFBC agents) against BC."""
    header = [
        "agent",
        "suite",
        "success % [95% CI] n",
        "collision %",
        "of which random step / follow run / pull",
        "timeout %",
        "loop %",
        "stall %",
        "steps to success",
        "bumps/game",
        "vs baseline (pp) [95% CI]",
        "AFBC vs BC (pp) [95% CI]",
        "lookahead vs none (pp) [95% CI]",
        "lookahead searched / replaced % of moves",
    ]
    body = []
    for r in rows:
        steps = r.get("mean_steps_to_success")
        body.append(
            [
                r["agent"],
                r["suite"],
                rate_cell(r),
                _pct(r["human_collision_rate"]),
                " / ".join(_pct(r.get(f"collision_{name}_rate")) for name in COLLISION_CAUSES.values()),
                _pct(r["timeout_rate"]),
                _pct(r["loop_rate"]),
                _pct(r.get("stall_rate")),
                "-" if is_missing(steps) else f"{steps:.0f}",
                f"{r['robot_bumps_per_game']:.2f}",
                *(_paired(r, *keys) for keys in PAIRED_COLUMNS.values()),
                _lookahead(r),
            ]
        )
    return header, body


def seeds_table(summary: list[dict]) -> tuple[list[str], list[list[str]]]:
    """Each learned agent's mean over its training seeds, the seeds' own rates, and the paired
    differences of the means (intervals over games and seeds)."""
    header = [
        "agent",
        "suite",
        "mean success % [95% CI] n",
        "per training seed %",
        "vs baseline (pp) [95% CI]",
        "AFBC vs BC (pp) [95% CI]",
        "lookahead vs none (pp) [95% CI]",
    ]
    body = [
        [
            r["agent"],
            r["suite"],
            rate_cell(r),
            ", ".join(
                f"{seed}: {100 * float(rate):.1f}"
                for seed, rate in zip(
                    r["train_seeds"].split(","), r["seed_success_rates"].split(","), strict=True
                )
            ),
            *(_paired(r, *keys) for keys in PAIRED_COLUMNS.values()),
        ]
        for r in summary
        if r.get("train_seeds")  # learned agents; baseline and oracle are in the tables above
    ]
    return header, body


def _lookahead(row: dict) -> str:
    """'4.1 / 2.3': shares of an agent with lookahead's moves it searched and replaced; '-' otherwise
    (also for results written before these columns existed)."""
    if is_missing(row.get("lookahead_replaced_rate")):
        return "-"
    return f"{_pct(row['lookahead_searched_rate'])} / {_pct(row['lookahead_replaced_rate'])}"


def _paired(row: dict, key: str, low: str, high: str) -> str:
    """'+8.0 [+4.1, +12.5]' in percentage points, or '-' where the row has no such comparison."""
    if is_missing(row.get(key)):
        return "-"
    return f"{100 * row[key]:+.1f} [{100 * row[low]:+.1f}, {100 * row[high]:+.1f}]"


def markdown(header: list[str], body: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in body]
    return "\n".join(lines)


def html_table(header: list[str], body: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    rows = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in body)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>"
