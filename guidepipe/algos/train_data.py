"""``TrainData``: the arrays the trainer reads from a processed dataset, rows being transitions."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass
class TrainData:
    """What the trainer needs from a processed dataset; rows are transitions."""

    obs: np.ndarray  # (N, *shape), float32 features or uint8 images (a memmap is fine)
    actions: np.ndarray  # (N,) int64
    rewards: np.ndarray  # (N,) float32
    terminal: np.ndarray  # (N,) bool
    next_index: np.ndarray  # (N,) int64, row of the next transition, -1 after the last row
    train_idx: np.ndarray  # rows of the training split
    val_idx: np.ndarray  # rows of the validation split

    @classmethod
    def from_processed(cls, ds: Any) -> TrainData:
        """From a ``ProcessedDataset`` (obs memmap + transitions DataFrame with a ``split`` column)."""
        tr = ds.transitions
        split = tr["split"].to_numpy()
        return cls(
            obs=ds.obs,
            actions=tr["action"].to_numpy(np.int64),
            rewards=tr["reward"].to_numpy(np.float32),
            terminal=tr["terminal"].to_numpy(bool),
            next_index=tr["next_index"].to_numpy(np.int64),
            train_idx=np.flatnonzero(split == "train"),
            val_idx=np.flatnonzero(split == "val"),
        )
