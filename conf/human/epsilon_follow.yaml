# The paper's "human imitation" agent: random action with probability epsilon, else follow a taut leash.
name: epsilon_follow
epsilon: 0.12
follow_steps: 3
taut_margin: null  # the leash is taut at leash - taut_margin; null: step_size / 4 (0.5 at step 2)
hesitate: 0.0
pull_away: 0.0
