"""Mirror augmentation in the trainer: mirrored batches, determinism and resume with it on."""

import numpy as np
import torch
from algos_data import configs

from guidepipe.algos.train_data import TrainData
from guidepipe.algos.trainer import Trainer
from guidepipe.representations.symmetry import lidar_symmetries

N_RAYS = 8
META = {"representation": {"name": "lidar", "options": {"n_rays": N_RAYS}}}


def lidar_like_data(n=300, seed=0):
    """Features shaped like an 8-ray lidar; the action is 'toward the goal offset' (mirror-equivariant)."""
    rng = np.random.default_rng(seed)
    x = rng.random((n, 3 * N_RAYS + 2)).astype(np.float32)
    x[:, -2:] = rng.uniform(-1, 1, (n, 2))
    gx, gy = x[:, -2], x[:, -1]
    actions = np.where(np.abs(gx) > np.abs(gy), np.where(gx > 0, 1, 0), np.where(gy > 0, 3, 2))
    val = rng.random(n) < 0.2
    nxt = np.where(np.arange(n) % 5 == 4, -1, np.arange(n) + 1)
    return TrainData(
        obs=x, actions=actions, rewards=np.full(n, -0.01, np.float32), terminal=nxt < 0,
        next_index=nxt, train_idx=np.flatnonzero(~val), val_idx=np.flatnonzero(val),
    )  # fmt: skip


def test_batches_are_mirrored_with_their_actions():
    model, train = configs(filter="exp", epochs=1)
    trainer = Trainer(lidar_like_data(), model, train, gamma=0.99, meta=META)
    rows = torch.arange(6)
    mirror = torch.tensor([0, 1, 2, 3, 2, 1])
    obs, actions = trainer._batch(rows, mirror)
    for i, m in enumerate(mirror.tolist()):
        index, sign, action_map = lidar_symmetries(N_RAYS)[m]
        expected = trainer.obs[i].numpy()[index] * sign
        np.testing.assert_array_equal(obs[i].numpy(), expected)
        assert int(actions[i]) == int(action_map[int(trainer.actions[i])])


def test_augmentation_off_or_unknown_representation_leaves_batches_alone():
    model, train = configs(augment=False)
    assert Trainer(lidar_like_data(), model, train, gamma=0.99, meta=META).sym is None
    model, train = configs()
    assert Trainer(lidar_like_data(), model, train, gamma=0.99, meta={}).sym is None


def test_augmented_training_is_deterministic_and_resumes_exactly(tmp_path):
    data = lidar_like_data()
    model, train = configs(filter="exp", epochs=3, patience=0)
    a = Trainer(data, model, train, gamma=0.99, meta=META)
    a.fit(tmp_path / "a")
    b = Trainer(data, model, train, gamma=0.99, meta=META)
    b.fit(tmp_path / "b")
    _, first = configs(filter="exp", epochs=1, patience=0)
    Trainer(data, model, first, gamma=0.99, meta=META).fit(tmp_path / "part", mirror_dir=tmp_path / "stable")
    c = Trainer(data, model, train, gamma=0.99, meta=META)
    c.resume(tmp_path / "stable" / "last.pt")
    c.fit(tmp_path / "c")
    for net in ("policy", "critic"):
        for x, y, z in zip(
            getattr(a, net).parameters(),
            getattr(b, net).parameters(),
            getattr(c, net).parameters(),
            strict=True,
        ):
            assert torch.equal(x, y) and torch.equal(x, z)


def test_afbc_that_keeps_every_row_trains_exactly_bc_on_the_same_mirrors(tmp_path):
    """BC is AFBC with f = 1 (DESIGN.md 6): the critic's initialisation must not move the mirrors."""
    data = lidar_like_data()
    policies = {}
    for name, overrides in {
        "bc": {"filter": "none"},
        "afbc-32": {"filter": "exp", "beta": 0.0},
        "afbc-64": {"filter": "exp", "beta": 0.0, "critic_width": 64},
    }.items():
        model, train = configs(epochs=2, **overrides)
        trainer = Trainer(data, model, train, gamma=0.99, meta=META)
        trainer.fit(tmp_path / name)
        policies[name] = trainer.policy.state_dict()
    for name in ("afbc-32", "afbc-64"):
        for key, weights in policies["bc"].items():
            assert torch.equal(policies[name][key], weights), (name, key)
