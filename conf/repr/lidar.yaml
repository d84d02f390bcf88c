# 360 rays from the robot, range 400/3; channels goal / human / obstacle-or-wall, plus the goal offset.
name: lidar
n_rays: 360
max_range: 133.33333333333334
pixel_width: 100
pixel_height: 75
max_obstacles: 6
history: 0  # steps of the players' past moves appended to the features (guidepipe/representations/history.py)
human_clearance: false  # the human's free run left/right/up/down appended (guidepipe/representations/clearance.py)
# route: where the map's shortest clear path from the human leads, 4 features appended
# (guidepipe/representations/route.py). Validation seed, recorded games with turns weighted: BC
# 50.5 / 41.5 / 39.5 -> 97.5 / 86 / 75.5; default scripted data, evaluation seed: 78 / 65.5 / 50 ->
# 98 / 92 / 72 (README). false: the paper's lidar.
route: true
# pull_safety: which leash pulls would walk the human into an obstacle, 9 flags appended
# (guidepipe/representations/pull_safety.py). Validation seed 777, 3 training seeds, 500 games: BC /
# AFBC-256 on one obstacle +1.6 / +2.5 points on the scripted data, +1.8 / +1.0 on the recordings;
# on three +2.7 / +3.8 and +1.9 / +2.0 (docs/results.md). false: without them.
pull_safety: true
