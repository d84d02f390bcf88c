name: baseline
agents: [baseline]
checkpoints: {}
greedy: true
temperature: 1.0
loop_breaking: false
