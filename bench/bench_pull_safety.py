"""Pull-safety throughput: states/s of ``repr.pull_safety``'s 9 flags on one core, fields already planned.

The flags are computed for every state an agent trained with them plays, and for every simulated
state of its lookahead (``NAME+plan``). Run alone with ``PYTHONPATH=. python bench/bench_pull_safety.py`` or
through ``bench/run.py``.
"""

from __future__ import annotations

import numpy as np

from bench.common import best_and_median, pass_rates
from guidepipe.env.core import reset
from guidepipe.env.maps import sample_maps
from guidepipe.env.params import EnvParams
from guidepipe.representations import pull_safety, route


def bench_pull_safety(maps: int = 200, copies: int = 20, repeats: int = 5) -> dict:
    """Best and median states/s over ``repeats`` passes: ``copies`` states per one-obstacle map, both
    players spread over the map (new spots each pass)."""
    params = EnvParams()  # the evaluation's maps
    suite = sample_maps(params, maps, seed=0, n_obstacles=1)
    rows = np.repeat(np.arange(maps), copies)
    state = reset(suite.start[rows], suite.goal[rows], suite.obstacles[rows], suite.obstacle_mask[rows])
    route.fields_for(params, state)  # plans every map once (cached after), as the route hint's bench does
    rng = np.random.default_rng(0)

    def new_spots() -> None:
        state.human[:] = rng.uniform([0.0, 0.0], [params.width, params.height], (len(rows), 2))
        state.robot[:] = state.human + rng.uniform(-params.leash, params.leash, (len(rows), 2))

    rates = pass_rates(lambda: pull_safety.pull_safety(params, state), len(rows), repeats, new_spots)
    best, median = best_and_median(rates)
    print(
        f"pull safety: {best:,.0f} states/s best, {median:,.0f} median ({len(rows)} states on {maps} one-obstacle maps)"
    )
    return {"pull_safety_states_per_s": round(best), "pull_safety_states_per_s_median": round(median)}


if __name__ == "__main__":
    bench_pull_safety()
