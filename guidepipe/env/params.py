"""Simulator parameters, action constants and the batched state (plain data, no logic)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

# The rules' version: part of the address of scripted data and checkpoints, so data and models made
# by older rules are not reused. 2: a robot on the leash circle by rounding is not dragged (it keeps
# its move), and a human colliding on a taut leash drags the robot.
SIMULATOR_VERSION = 2

LEFT, RIGHT, UP, DOWN, STAY = 0, 1, 2, 3, 4
N_ACTIONS = 5
ACTION_NAMES = ("left", "right", "up", "down", "stay")
# Unit moves per action, screen convention (y grows downward).
DIRECTIONS = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0], [0.0, 0.0]])


@dataclass(frozen=True)
class RewardWeights:
    goal: float = 1.0
    human_collision: float = -1.0
    robot_collision: float = -0.1
    step: float = -0.01


@dataclass(frozen=True)
class HumanParams:
    """The paper's epsilon leash-follower and its variants (DESIGN.md section 3)."""

    epsilon: float = 0.12  # probability of a uniformly random action
    follow_steps: int = 3  # extra steps taken toward the robot after feeling a taut leash
    # The leash counts as taut at ``leash - taut_margin``; None: ``step_size / 4`` (DESIGN.md section 3),
    # so it follows the step (0.5 at the paper's step of 2). Read it as ``EnvParams.taut_length``.
    taut_margin: float | None = None
    hesitate: float = 0.0  # probability of ignoring a taut leash for one step
    pull_away: float = 0.0  # probability of stepping away from the robot instead of toward it


@dataclass(frozen=True)
class EnvParams:
    width: float = 400.0
    height: float = 300.0
    radius: float = 5.0
    # How far inside the border a player's centre must stay. 0 as in the original game code (a
    # player leaves the map when its centre does); with it the baseline reproduces the published
    # 98% / 82%, while a whole-disc rule (wall_margin = radius) gives 95% / 78% (see README).
    wall_margin: float = 0.0
    step_size: float = 2.0
    leash: float = 50.0
    max_steps: int = 300
    goal_radius: float = 37.5
    n_obstacles: int = 1
    obstacle_min: float = 30.0
    obstacle_max: float = 100.0
    gamma: float = 0.99
    rewards: RewardWeights = field(default_factory=RewardWeights)
    human: HumanParams = field(default_factory=HumanParams)

    @property
    def taut_margin(self) -> float:
        """The human's ``taut_margin``, or ``step_size / 4`` where it is None (DESIGN.md section 3)."""
        margin = self.human.taut_margin
        return self.step_size / 4 if margin is None else margin

    @property
    def taut_length(self) -> float:
        """The leash length from which the human feels the pull (``leash - taut_margin``)."""
        return self.leash - self.taut_margin


def obstacle_sides(params: EnvParams) -> tuple[int, int]:
    """Integer obstacle sides allowed by ``obstacle_min..obstacle_max`` (like the recordings' maps):
    fractional bounds round inward, so no sampled side falls outside them."""
    return math.ceil(params.obstacle_min), math.floor(params.obstacle_max)


@dataclass(frozen=True)
class State:
    """Struct of arrays; every field has the batch as its leading axis."""

    robot: np.ndarray  # (B,2) float64
    human: np.ndarray  # (B,2) float64
    goal: np.ndarray  # (B,2) goal centre
    obstacles: np.ndarray  # (B,K,4) x, y, w, h
    obstacle_mask: np.ndarray  # (B,K) bool, False for padding
    t: np.ndarray  # (B,) int, steps taken
    done: np.ndarray  # (B,) bool, terminated or truncated
    follow_left: np.ndarray  # (B,) int, human model memory: follow steps remaining
    follow_action: np.ndarray  # (B,) int, human model memory: the follow move

    @property
    def batch_size(self) -> int:
        return self.robot.shape[0]

    def take(self, rows: np.ndarray) -> State:
        """The games ``rows`` (indices, which may repeat, a slice or a boolean mask)."""
        return State(**{f.name: getattr(self, f.name)[rows] for f in fields(self)})
