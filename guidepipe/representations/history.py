"""Motion history: the players' moves over the last ``history`` steps, for ``repr.history > 0``.

One frame cannot show what the human is about to do: after a taut pull the human keeps walking
``follow_steps`` more steps along the pulled axis (the person's own momentum), and nothing in a
single frame tells a following human from a standing one. Their last moves do, and a guide that
sees only one frame has to guess (the expert's actions depend on that run). The robot observes
these moves directly (it saw where both were a step ago), so they are fair features.

Positions are kept as ``(B, history, 4)`` arrays of ``[robot x, robot y, human x, human y]``,
oldest first, the current frame excluded. Before the first step of a game the past is the start
position repeated (no move). Features are the displacements between consecutive frames, newest
first, in units of the env step: ``(B, 4 * history)`` float32, each about -1, 0 or 1.
"""

from __future__ import annotations

import numpy as np

from guidepipe.env.params import State

COLUMNS = 4  # robot x, robot y, human x, human y
HUMAN = slice(2, 4)
FEATURES_PER_STEP = 2  # the human's dx, dy


def positions(state: State) -> np.ndarray:
    """``(B, 4)`` current robot and human positions."""
    return np.concatenate([np.asarray(state.robot), np.asarray(state.human)], axis=1).astype(np.float64)


def motion_features(state: State, past: np.ndarray, step_size: float) -> np.ndarray:
    """The human's displacement over each of the last ``history`` steps, newest first: (B, 2 * history).

    Only the human's: the robot's own last moves predict its next action so well that a cloned
    policy learns to repeat itself (the copycat problem of imitation with history), measured
    as a collapse in success while validation accuracy rose.
    """
    now = positions(state)[:, None, HUMAN]
    frames = np.concatenate([np.asarray(past, dtype=np.float64)[:, :, HUMAN], now], axis=1)  # oldest .. now
    moves = np.diff(frames, axis=1)[:, ::-1] / step_size  # newest first
    return moves.reshape(len(now), -1).astype(np.float32)


def past_from_frames(episode: np.ndarray, robot: np.ndarray, human: np.ndarray, history: int) -> np.ndarray:
    """``(N, history, 4)`` past positions of every recorded frame (rows sorted by episode, then t).

    Frames before an episode's first are its first frame repeated, as at a live reset.
    """
    pos = np.concatenate([robot, human], axis=1).astype(np.float64)
    n = len(pos)
    row = np.arange(n)
    change = np.concatenate([[True], episode[1:] != episode[:-1]])
    first = np.maximum.accumulate(np.where(change, row, 0))  # first row of each row's episode
    out = np.empty((n, history, COLUMNS))
    for j in range(history):  # slot j holds the frame history - j steps back
        back = np.maximum(row - (history - j), first)
        out[:, j] = pos[back]
    return out


class PastPositions:
    """Rolling ``(B, history, 4)`` buffer of a live batch: ``reset`` at a game's start, ``push`` after
    computing each step's features (so the next call sees this step as the past)."""

    def __init__(self, history: int) -> None:
        self.history = history
        self.past: np.ndarray | None = None

    def reset(self, state: State) -> None:
        self.past = np.repeat(positions(state)[:, None, :], self.history, axis=1)

    def get(self, state: State) -> np.ndarray:
        if self.past is None or len(self.past) != state.batch_size:
            self.reset(state)
        return self.past

    def restart(self, state: State, rows: np.ndarray) -> None:
        """Games ``rows`` of ``state`` have just started: their past is their first frame repeated."""
        if self.history and self.past is not None:
            self.past[rows] = np.repeat(positions(state)[rows][:, None, :], self.history, axis=1)

    def push(self, state: State) -> None:
        past = self.get(state)
        self.past = np.concatenate([past[:, 1:], positions(state)[:, None, :]], axis=1)
