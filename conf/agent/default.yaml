# Agents played by `guidepipe evaluate`. Learned agents are found by name in train runs (see README).
name: default
agents: [baseline]
checkpoints: {}
greedy: false  # sample from the policy: measured better than argmax on a validation seed (README)
temperature: 1.0  # sample from pi^(1/T); lower sharpens (README, "Measured results")
loop_breaking: false
