"""Synthetic datasets and small configs for the learning tests (no dependence on collect/preprocess)."""

from __future__ import annotations

import numpy as np
from omegaconf import OmegaConf

from guidepipe.algos.train_data import TrainData
from guidepipe.config import ModelConfig, TrainConfig


def configs(**overrides):
    """(model, train) sections as typed DictConfigs; keys go to whichever section has them."""
    model = OmegaConf.structured(ModelConfig(hidden=[32], critic_width=32))
    # toy problems: a fast learning rate and the raw weights (the defaults suit real datasets)
    train = OmegaConf.structured(
        TrainConfig(device="cpu", progress=False, batch_size=64, patience=0, lr=1e-3, ema=0.0)
    )
    for key, value in overrides.items():
        (model if key in model else train)[key] = value
    return model, train


def classification_data(n: int = 1200, seed: int = 0) -> TrainData:
    """Action = a fixed linear rule of 8 features with 5 classes; one-step episodes; 80/20 split."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 8)).astype(np.float32)
    w = np.random.default_rng(99).normal(size=(8, 5))
    actions = (x @ w + np.array([1.0, 0.5, 0, 0, 0])).argmax(axis=1)
    val = rng.random(n) < 0.2
    return TrainData(
        obs=x, actions=actions, rewards=np.zeros(n, np.float32), terminal=np.ones(n, bool),
        next_index=-np.ones(n, np.int64), train_idx=np.flatnonzero(~val), val_idx=np.flatnonzero(val),
    )  # fmt: skip


def mixed_quality_data(n: int = 1500, bad_share: float = 0.6, seed: int = 0):
    """In every state the data holds a good action (reward +1) and, more often, a bad one (-1).

    The good action is 0 if x0 > 0 else 1; the bad one is 2 if x0 > 0 else 3. Returns data, good actions.
    """
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 4)).astype(np.float32)
    good = np.where(x[:, 0] > 0, 0, 1)
    bad = np.where(x[:, 0] > 0, 2, 3)
    is_bad = rng.random(n) < bad_share
    val = rng.random(n) < 0.2
    data = TrainData(
        obs=x, actions=np.where(is_bad, bad, good), rewards=np.where(is_bad, -1.0, 1.0).astype(np.float32),
        terminal=np.ones(n, bool), next_index=-np.ones(n, np.int64),
        train_idx=np.flatnonzero(~val), val_idx=np.flatnonzero(val),
    )  # fmt: skip
    return data, good


def write_processed_like(cfg, episodes: int = 100, steps: int = 10, seed: int = 0):
    """A processed dataset where ``keys.processed_dir(cfg)`` expects it, made without collect/preprocess.

    Random states featurised by the configured representation; the actions are the baseline's
    (step from the human toward the goal), so a policy can learn them; each episode ends with +1.
    """
    import pandas as pd

    from guidepipe import representations
    from guidepipe.agents.baseline import BaselineAgent
    from guidepipe.config import env_params
    from guidepipe.data import keys
    from guidepipe.data.processed import write_processed
    from guidepipe.representations.sampling import random_states

    params = env_params(cfg.collect_env, cfg.human)
    rep = representations.build(cfg.repr, params)
    n = episodes * steps
    states = random_states(params, n, n_obstacles=2, seed=seed)
    episode = np.repeat(np.arange(episodes), steps)
    last = np.tile(np.arange(steps) == steps - 1, episodes)
    val_episodes = np.random.default_rng(seed).random(episodes) < 0.25
    table = pd.DataFrame({
        "episode": episode, "t": np.tile(np.arange(steps), episodes),
        "action": BaselineAgent().act(states), "reward": np.where(last, 1.0, -0.01),
        "terminal": last, "truncated": False, "return": 0.0,
        "split": np.where(val_episodes[episode], "val", "train"),
        "next_index": np.where(last, -1, np.arange(n) + 1), "skill": 0,
    })  # fmt: skip
    meta = {"representation": rep.meta(), "config_hash": "synthetic", "source": {"content_hash": "synthetic"}}
    target = keys.processed_dir(cfg)
    write_processed(target, [rep(states)], tuple(rep.shape), np.dtype(rep.dtype).name, table, meta)
    return target, states
