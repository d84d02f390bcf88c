"""Lidar feature throughput on one core, against DESIGN.md section 9's lidar target (50,000 states/s,
360 rays, 6 obstacles), in two forms:

- default: the representation conf/config.yaml composes (conf/repr/lidar.yaml: with the route hint
  and the pull flags, 1095 features), built for the data's env (``collect_env``) as preprocessing
  builds it; states on 200 solvable maps of that env with their fields planned first (once per map,
  as preprocessing and evaluation do), new player spots each pass, so the route hint plans every
  carrot; the same states again show its carrot cache.
- plain: the paper's lidar (``repr.route=false repr.pull_safety=false``, 1082 features) on 20,000
  random 6-obstacle states, each on its own map: the figure of every earlier bench.

The caster is plain numpy (single-threaded element-wise ufuncs), so no thread setting is needed.
Run alone with ``PYTHONPATH=. .venv/bin/python bench/bench_lidar.py`` or through ``bench/run.py``.
"""

from __future__ import annotations

import numpy as np

from bench.common import best_and_median, default_cfg, pass_rates, rate
from guidepipe.config import ReprConfig, env_params
from guidepipe.env.maps import sample_maps
from guidepipe.env.params import EnvParams
from guidepipe.representations import build, route, states_from_arrays
from guidepipe.representations.sampling import random_players, random_states

TARGET = 50_000  # states/s (the original implementation manages about 240)


def measure_plain(n_states: int = 20_000, repeats: int = 5) -> dict:
    """Best and median states/s of the paper's lidar over ``repeats`` passes on ``n_states`` random
    6-obstacle states."""
    params = EnvParams(goal_radius=12.5, n_obstacles=6)
    states = random_states(params, n_states, n_obstacles=6, seed=0)
    lidar = build(ReprConfig(name="lidar"), params)
    lidar(states)  # warm up allocations
    best, median = best_and_median(pass_rates(lambda: lidar(states), n_states, repeats))
    return {"best": best, "median": median, "n_states": n_states, "width": lidar.shape[0],
            "n_rays": lidar.options.n_rays, "n_obstacles": 6}  # fmt: skip


def measure_default(maps: int = 200, copies: int = 100, repeats: int = 5) -> dict:
    """Best and median states/s of the default lidar features over ``repeats`` passes: ``copies``
    states on each of ``maps`` maps, new player spots each pass; and the best rate of the same states
    again (the route hint's carrots from its cache)."""
    cfg = default_cfg(["stage=preprocess"])
    params = env_params(cfg.collect_env, cfg.collect_human)
    lidar = build(cfg.repr, params)
    suite = sample_maps(params, maps, seed=0)
    rows = np.repeat(np.arange(maps), copies)
    rects, mask = suite.obstacles[rows], suite.obstacle_mask[rows]
    state = states_from_arrays(*random_players(params, rects, mask, np.random.default_rng(0)),
                               suite.goal[rows], rects, mask)  # fmt: skip
    route.clear_cache()  # no earlier bench's plans
    # The features plan with the params their geometry gives (the cache is keyed by them), not the env's.
    planning = rate(lambda: route.fields_for(lidar.geometry.env_params(), state), maps)
    lidar(state)  # warm up allocations (these spots are not timed)
    rng = np.random.default_rng(1)

    def new_spots() -> None:
        state.robot[:], state.human[:] = random_players(params, rects, mask, rng)

    best, median = best_and_median(pass_rates(lambda: lidar(state), len(rows), repeats, new_spots))
    cached = max(pass_rates(lambda: lidar(state), len(rows), repeats))
    return {"best": best, "median": median, "cached": cached, "n_states": len(rows), "maps": maps,
            "width": lidar.shape[0], "n_obstacles": params.n_obstacles, "plan_ms_per_map": 1000 / planning,
            "options": {k: cfg.repr[k] for k in ("route", "pull_safety", "human_clearance", "history")}}  # fmt: skip


def bench_lidar() -> dict:
    default, plain = measure_default(), measure_plain()
    print(
        f"lidar, default features ({default['width']}: conf/repr/lidar.yaml, {_extras(default['options'])}): "
        f"{default['best']:,.0f} states/s best, {default['median']:,.0f} median ({default['n_states']} states "
        f"on {default['maps']} {default['n_obstacles']}-obstacle maps, new spots each pass, maps planned "
        f"first: {default['plan_ms_per_map']:.0f} ms each); the same states again, carrots from the cache: "
        f"{default['cached']:,.0f} states/s; target {TARGET:,} (DESIGN.md section 9, lidar features)"
    )
    print(
        f"lidar, plain ({plain['width']}: repr.route=false repr.pull_safety=false, the earlier benches' figure): "
        f"{plain['best']:,.0f} states/s best, {plain['median']:,.0f} median ({plain['n_states']} states, "
        f"{plain['n_rays']} rays, {plain['n_obstacles']} obstacles; target {TARGET:,}, the same)"
    )
    return {
        "lidar_default_states_per_s": round(default["best"]),
        "lidar_default_states_per_s_median": round(default["median"]),
        "lidar_default_cached_states_per_s": round(default["cached"]),
        "lidar_default_meets_target": default["best"] >= TARGET,
        "lidar_default_features": default["width"],
        "lidar_default_options": default["options"],
        "lidar_default_n_states": default["n_states"],
        "lidar_states_per_s": round(plain["best"]),  # the plain lidar: the key every earlier bench wrote
        "lidar_states_per_s_median": round(plain["median"]),
        "lidar_target_states_per_s": TARGET,
        "lidar_meets_target": plain["best"] >= TARGET,
        "n_states": plain["n_states"],
        "n_rays": plain["n_rays"],
        "n_obstacles": plain["n_obstacles"],
    }


def _extras(options: dict) -> str:
    """The appended features a config turns on, e.g. "route, pull_safety" ("none" for the plain lidar)."""
    on = [name for name, value in options.items() if value]
    return ", ".join(on) or "none"


if __name__ == "__main__":
    bench_lidar()
