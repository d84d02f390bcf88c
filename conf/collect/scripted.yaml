# Scripted two-player games on collect_env (default env=recordings: the recorded games' rules, 6
# obstacles, goal radius 12.5), planner guide vs the human model. Validation seed, BC with the route
# hint: 98 / 85.5 / 77 on 0 / 1 / 3 obstacles against 98 / 81 / 70 for the same number of games on
# the evaluation's 0/1/3-obstacle maps (env@collect_env=paper collect.obstacle_counts=[0,1,3]):
# more obstacle encounters per game (docs/results.md, "What moved the results").
source: scripted
name: scripted
games: 200
seed: ${seed}  # the top-level seed=N (0) unless set here
path: ""
obstacle_counts: []  # games split evenly over these counts; empty: collect_env.n_obstacles in every game
max_steps: 1000  # longer than collect_env.max_steps: the recordings run up to 1,140 frames (median 220); the manifest's rules.max_steps
# Skill levels of the scripted guide (guidepipe/agents/scripted.py), mixed per game by weight.
# pause_prob / pause_len: reaction pauses (both players idle); wrong_move_prob: a random move;
# clearance (smaller) and carrot_ahead (larger): sloppy corner cutting.
skills:
  - {name: expert, weight: 0.5, pause_prob: 0.006, pause_len: 8, wrong_move_prob: 0.01, clearance: 8.0, carrot_ahead: 8.0}
  - {name: average, weight: 0.35, pause_prob: 0.01, pause_len: 10, wrong_move_prob: 0.04, clearance: 5.0, carrot_ahead: 12.0}
  - {name: novice, weight: 0.15, pause_prob: 0.015, pause_len: 12, wrong_move_prob: 0.08, clearance: 2.0, carrot_ahead: 20.0}
