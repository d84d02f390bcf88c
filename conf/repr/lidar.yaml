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
pull_safety: false  # which leash pulls would walk the human into an obstacle, 9 flags (guidepipe/representations/pull_safety.py)
