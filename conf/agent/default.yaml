# Agents played by `guidepipe evaluate`. Learned agents are found by name in train runs (see README).
name: default
agents: [baseline, oracle, bc, afbc-128, afbc-256, afbc-512]  # learned ones without a checkpoint are skipped with a note
checkpoints: {}
greedy: false  # sample from the policy: measured better than argmax on a validation seed (docs/results.md)
temperature: 0.5  # sample from pi^(1/T): 0.5 beat 1 (and argmax) on the validation seed (docs/results.md)
loop_breaking: false
# learned agents do not play a robot move whose taut leash starts the human on an unsafe follow run,
# unless every move does (guidepipe/agents/pull_shield.py; README "Pull shield at inference"): the robot uses the
# rules at inference, so it is opt-in
pull_shield: false
# agents named NAME+plan (bc+plan, afbc-256+plan): the learned agent with lookahead at inference, its
# risky moves vetoed by simulated games (guidepipe/agents/lookahead.py; README "Lookahead")
plan:
  horizon: 16
  rollouts: 4
  tolerance: 0.0
  search: progress  # a risky move is replaced by the one whose simulated games make the most route progress (veto: the safest)
  hold: 5           # each axis move is also simulated held for 5 steps (how the human is walked round a corner)
  margin: 0.0       # route units: moves this close to the best are sampled by the policy; 0: the best
                    # (validation seed: +0.0 to +2.3 points against 5 on 6 agent/suite pairs, docs/results.md)
  stall: 40         # also search where the human made less than stall_progress route units of progress
  stall_progress: 20.0  # over the last `stall` steps (stall: 0 searches risky proposals only)
