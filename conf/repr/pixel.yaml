# The pixel representation (DESIGN.md section 5).
name: pixel
n_rays: 360
max_range: 133.33333333333334
pixel_width: 100
pixel_height: 75
max_obstacles: 6
history: 0  # pixel features are images: no motion history
human_clearance: false  # images: no appended features
route: false  # images: no appended features
pull_safety: false  # images: no appended features
