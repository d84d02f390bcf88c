# @package _global_
# The default pipeline, then BC and AFBC-256 evaluated also with lookahead at inference (agents
# bc+plan, afbc-256+plan; guidepipe/agents/lookahead.py, README "Lookahead at inference"): each
# proposed move is played out in agent.plan.rollouts simulated continuations of agent.plan.horizon
# steps, and a move that walks the human into an obstacle more often than the safest move is vetoed.
experiment_name: lookahead
pipeline:
  models: [bc, afbc-256]
  evaluate_agents: [baseline, oracle, bc+plan, afbc-256+plan]
