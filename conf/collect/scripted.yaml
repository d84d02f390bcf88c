# Scripted two-player games on collect_env (env=paper: the evaluation's rules), planner guide vs the
# human model, on maps with 0, 1 and 3 obstacles like the evaluation suites. Data on the recordings'
# maps (env@collect_env=recordings collect.obstacle_counts=[]) gave BC ~45% on the evaluation (README).
source: scripted
name: scripted
games: 200
seed: 0
path: ""
obstacle_counts: [0, 1, 3]  # games split evenly over these counts; empty: collect_env.n_obstacles in every game
max_steps: 1000  # longer than collect_env.max_steps: the recordings run up to ~700 frames
# Skill levels of the scripted guide (guidepipe/agents/scripted.py), mixed per game by weight.
# pause_prob / pause_len: reaction pauses (both players idle); wrong_move_prob: a random move;
# clearance (smaller) and carrot_ahead (larger): sloppy corner cutting.
skills:
  - {name: expert, weight: 0.5, pause_prob: 0.006, pause_len: 8, wrong_move_prob: 0.01, clearance: 8.0, carrot_ahead: 8.0}
  - {name: average, weight: 0.35, pause_prob: 0.01, pause_len: 10, wrong_move_prob: 0.04, clearance: 5.0, carrot_ahead: 12.0}
  - {name: novice, weight: 0.15, pause_prob: 0.015, pause_len: 12, wrong_move_prob: 0.08, clearance: 2.0, carrot_ahead: 20.0}
