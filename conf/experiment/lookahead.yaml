# @package _global_
# The default pipeline, then BC and AFBC-256 evaluated also with lookahead at inference (agents
# bc+plan, afbc-256+plan; guidepipe/agents/lookahead.py, README "Lookahead at inference"): each
# proposed move is played out in agent.plan.rollouts simulated continuations of agent.plan.horizon
# steps; a proposal that walks the human into an obstacle, or any move of a stalled game, is replaced
# by the move whose continuations make the most route progress (agent.plan.search=progress; =veto: the
# safest moves).
experiment_name: lookahead
pipeline:
  models: [bc, afbc-256]
  evaluate_agents: [baseline, oracle, bc+plan, afbc-256+plan]
