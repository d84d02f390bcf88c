# Like the recorded human-human games: goal radius 0.25 L, 6 obstacles. The rules of the recorded games (collect=import).
name: recordings
width: 400
height: 300
radius: 5
wall_margin: 0  # a player leaves the map when its centre does (original game code)
step_size: 2
leash: 50
max_steps: 300
goal_radius: 12.5
n_obstacles: 6
obstacle_min: 30
obstacle_max: 100
gamma: 0.99
rewards: {goal: 1.0, human_collision: -1.0, robot_collision: -0.1, step: -0.01}
