"""Route hint throughput: states/s of ``repr.route``'s carrot on one core, fields already planned.

The hint is computed for every simulated state of the lookahead agents (``NAME+plan``), where it is
the largest single cost, so its speed sets theirs. Run alone with ``PYTHONPATH=. python bench/bench_route.py``
or through ``bench/run.py``.
"""

from __future__ import annotations

import time

import numpy as np

from bench.common import best_and_median, rate
from guidepipe.env.core import reset
from guidepipe.env.maps import sample_maps
from guidepipe.env.params import EnvParams
from guidepipe.representations import route


def bench_route(maps: int = 200, copies: int = 20, repeats: int = 5) -> dict:
    """Best and median states/s over ``repeats`` passes: ``copies`` states per one-obstacle map, the
    humans spread over the map (the lookahead's batches: every game's state repeated). Each pass
    draws new human spots, so its carrots are planned, not served from the hint's cache by (map,
    spot); the same states again measure the cache."""
    params = EnvParams()  # the evaluation's maps
    suite = sample_maps(params, maps, seed=0, n_obstacles=1)
    rows = np.repeat(np.arange(maps), copies)
    state = reset(suite.start[rows], suite.goal[rows], suite.obstacles[rows], suite.obstacle_mask[rows])
    rng = np.random.default_rng(0)
    route.clear_cache()  # bench_pull_safety, run just before, plans these same maps
    start = time.perf_counter()
    route.fields_for(params, state)  # plans every map once (cached after)
    plan_seconds = time.perf_counter() - start
    rates, cached = [], []
    for _ in range(repeats):
        state.human[:] = rng.uniform([0.0, 0.0], [params.width, params.height], (len(rows), 2))
        for out in (rates, cached):  # new spots, then the same ones again
            out.append(rate(lambda: route.route_hint(params, state), len(rows)))
    best, median = best_and_median(rates)
    print(
        f"route hint: {best:,.0f} states/s best, {median:,.0f} median ({len(rows)} states on {maps} "
        f"one-obstacle maps, new human spots each pass; planning the maps {plan_seconds:.1f} s, "
        f"{1000 * plan_seconds / maps:.0f} ms each); the same states again, from its cache: {max(cached):,.0f} states/s"
    )
    return {
        "route_hint_states_per_s": round(best),
        "route_hint_states_per_s_median": round(median),
        "route_hint_cached_states_per_s": round(max(cached)),
        "route_plan_ms_per_map": round(1000 * plan_seconds / maps, 1),
        "n_states": len(rows),
    }


if __name__ == "__main__":
    bench_route()
