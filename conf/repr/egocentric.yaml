# The egocentric representation (DESIGN.md section 5).
name: egocentric
n_rays: 360
max_range: 133.33333333333334
pixel_width: 100
pixel_height: 75
max_obstacles: 6
history: 0  # steps of the players' past moves appended to the features (guidepipe/representations/history.py)
human_clearance: false  # the human's free run left/right/up/down appended (guidepipe/representations/clearance.py)
route: false  # where the shortest clear path from the human leads, 4 features (guidepipe/representations/route.py)
pull_safety: false  # which leash pulls would walk the human into an obstacle, 9 flags (guidepipe/representations/pull_safety.py)
