"""The trainer: the critic learns known values, BC learns, AFBC prefers good actions, runs repeat exactly."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import torch
from algos_data import classification_data, configs, mixed_quality_data

from guidepipe.algos.checkpoint import load_checkpoint
from guidepipe.algos.train_data import TrainData
from guidepipe.algos.trainer import Trainer
from guidepipe.errors import GuidepipeError


def chain_data(copies: int = 16) -> TrainData:
    """s0 -a1-> s1 -a1-> s2 -a1-> end with reward 1 on the last step; also s0 -a2-> end with reward -1.

    By hand with gamma 0.99: Q(s2,1) = 1, Q(s1,1) = 0.99, Q(s0,1) = 0.99^2 = 0.9801, Q(s0,2) = -1.
    States are one-hot over 4 features.
    """
    obs, actions, rewards, terminal, nxt = [], [], [], [], []
    for _ in range(copies):
        base = len(actions)
        for s, (a, r, done) in enumerate([(1, 0.0, False), (1, 0.0, False), (1, 1.0, True)]):
            obs.append(np.eye(4, dtype=np.float32)[s])
            actions.append(a), rewards.append(r), terminal.append(done)
            nxt.append(-1 if done else base + s + 1)
        obs.append(np.eye(4, dtype=np.float32)[0])
        actions.append(2), rewards.append(-1.0), terminal.append(True), nxt.append(-1)
    rows = np.arange(len(actions))
    return TrainData(
        np.stack(obs), np.array(actions), np.array(rewards, np.float32), np.array(terminal),
        np.array(nxt), rows, rows,
    )  # fmt: skip


def test_critic_recovers_hand_computed_q_values():
    model, train = configs(target_update=0.05, critic_lr=3e-3)
    trainer = Trainer(chain_data(), model, train, gamma=0.99)
    rows = torch.arange(len(trainer.actions))
    for _ in range(600):
        trainer.update(rows)
    with torch.no_grad():
        q = trainer.critic(torch.eye(4)[:3])
    assert q[2, 1].item() == pytest.approx(1.0, abs=0.02)
    assert q[1, 1].item() == pytest.approx(0.99, abs=0.02)
    assert q[0, 1].item() == pytest.approx(0.99**2, abs=0.02)
    assert q[0, 2].item() == pytest.approx(-1.0, abs=0.02)


def test_last_row_of_an_episode_does_not_bootstrap():
    data = chain_data(copies=1)
    data.terminal[:] = False  # truncated episode: the last rows (next_index -1) still must not bootstrap
    model, train = configs()
    trainer = Trainer(data, model, train, gamma=0.99)
    assert trainer.done.tolist() == [0.0, 0.0, 1.0, 1.0]
    # and they have no TD target: nothing records what came after a timeout
    assert trainer.has_target.tolist() == [True, True, False, False]


def test_a_batch_of_timed_out_last_rows_leaves_the_critic_as_it_was():
    data = chain_data()
    last = np.flatnonzero((data.next_index < 0) & (data.actions == 1))
    data.terminal[last] = False  # s2 -a1-> ends by timeout: its future is not recorded
    model, train = configs()
    trainer = Trainer(data, model, train, gamma=0.99)
    before = copy.deepcopy(trainer.critic.state_dict())
    trainer.update(torch.from_numpy(last))  # taken as terminal, this would train Q(s2, 1) toward 1
    for key, weights in trainer.critic.state_dict().items():
        assert torch.equal(weights, before[key]), key
    trainer.update(torch.arange(len(trainer.actions)))  # the other rows still train it
    assert any(not torch.equal(w, before[k]) for k, w in trainer.critic.state_dict().items())


def test_bc_beats_the_majority_class(tmp_path):
    data = classification_data()
    majority = np.bincount(data.actions[data.val_idx]).max() / len(data.val_idx)
    model, train = configs(filter="none", epochs=15)
    result = Trainer(data, model, train, gamma=0.99).fit(tmp_path)
    assert result.best_val_acc > majority + 0.25
    assert result.best_val_acc > 0.8


def _prob_of_good(trainer: Trainer, data: TrainData, good: np.ndarray) -> float:
    with torch.no_grad():
        probs = torch.softmax(trainer.policy(torch.from_numpy(data.obs)), dim=1)
    return probs[torch.arange(len(good)), torch.from_numpy(good)].mean().item()


def test_afbc_puts_more_probability_on_good_actions_than_bc(tmp_path):
    data, good = mixed_quality_data()
    probs = {}
    for filt in ("none", "exp", "binary"):
        model, train = configs(
            filter=filt, epochs=12, beta=2.0, critic_lr=1e-3, target_update=0.05, normalize_advantage=False
        )
        trainer = Trainer(data, model, train, gamma=0.99)
        result = trainer.fit(tmp_path / filt)
        probs[filt] = _prob_of_good(trainer, data, good)
        if filt != "none":
            assert 0 < result.history[-1]["mean_weight"] < 1  # bad actions are down-weighted
    assert probs["none"] < 0.45  # BC copies the majority: the bad action
    assert probs["exp"] > probs["none"] + 0.25
    assert probs["binary"] > probs["none"] + 0.25
    assert probs["binary"] > 0.6


def test_binary_filter_reports_filtered_share(tmp_path):
    data, _ = mixed_quality_data(n=600)
    model, train = configs(filter="binary", epochs=6, critic_lr=1e-3, target_update=0.05)
    history = Trainer(data, model, train, gamma=0.99).fit(tmp_path).history
    assert 0.3 < history[-1]["filtered_share"] < 0.9  # about the 60% bad actions once the critic knows


def _weights(trainer: Trainer) -> list[torch.Tensor]:
    nets = [trainer.policy, trainer.averaged]
    nets += [trainer.critic, trainer.target] if trainer.critic is not None else []
    return [p.detach().clone() for net in nets for p in net.state_dict().values()]


@pytest.mark.parametrize("filt", ["none", "exp"])
def test_same_seed_gives_identical_weights(tmp_path, filt):
    data, _ = mixed_quality_data(n=400)
    runs = []
    for seed in (0, 0, 1):
        model, train = configs(filter=filt, epochs=2, seed=seed)
        trainer = Trainer(data, model, train, gamma=0.99)
        trainer.fit(tmp_path / f"{seed}-{len(runs)}")
        runs.append(_weights(trainer))
    assert all(torch.equal(a, b) for a, b in zip(runs[0], runs[1], strict=True))
    assert not all(torch.equal(a, b) for a, b in zip(runs[0], runs[2], strict=True))


@pytest.mark.parametrize("filt", ["none", "exp"])
def test_resume_equals_an_uninterrupted_run(tmp_path, filt):
    data, _ = mixed_quality_data(n=400)
    model, train = configs(filter=filt, epochs=4, patience=3)
    whole = Trainer(data, model, train, gamma=0.99)
    full = whole.fit(tmp_path / "whole")

    model, first = configs(filter=filt, epochs=2, patience=3)
    Trainer(data, model, first, gamma=0.99).fit(tmp_path / "part", mirror_dir=tmp_path / "stable")
    resumed = Trainer(data, model, train, gamma=0.99)
    resumed.resume(tmp_path / "stable" / "last.pt")
    assert resumed.epoch == 2
    again = resumed.fit(tmp_path / "resumed")

    assert all(torch.equal(a, b) for a, b in zip(_weights(whole), _weights(resumed), strict=True))
    assert (full.best_epoch, full.best_val_acc, full.epochs) == (
        again.best_epoch,
        again.best_val_acc,
        again.epochs,
    )
    best_a, best_b = load_checkpoint(full.best_path), load_checkpoint(again.best_path)
    assert all(torch.equal(best_a["policy"][k], best_b["policy"][k]) for k in best_a["policy"])
    assert [h["val_acc"] for h in full.history] == [h["val_acc"] for h in again.history]


def test_checkpoints_hold_what_evaluation_and_resume_need(tmp_path):
    data, _ = mixed_quality_data(n=300)
    model, train = configs(filter="exp", epochs=1)
    meta = {"representation": {"name": "fake"}, "config": {"seed": 0}}
    result = Trainer(data, model, train, gamma=0.99, meta=meta).fit(tmp_path)
    best, last = load_checkpoint(result.best_path), load_checkpoint(result.last_path)
    for ckpt in (best, last):
        assert ckpt["representation"] == {"name": "fake"} and ckpt["config"] == {"seed": 0}
        assert ckpt["obs_shape"] == [4] and ckpt["model"]["critic_width"] == 32
    assert {"policy_opt", "critic_opt", "critic_target", "rng", "state", "history"} <= set(last)
    assert last["epoch"] == 1


def test_early_stopping_on_validation_accuracy(tmp_path):
    data = classification_data(n=300)
    model, train = configs(filter="none", epochs=50, patience=2, lr=0.0)  # lr 0: never improves
    result = Trainer(data, model, train, gamma=0.99).fit(tmp_path)
    assert result.stopped_early and result.epochs == 3 and result.best_epoch == 1


def test_pixel_observations_train_with_the_cnn(tmp_path):
    rng = np.random.default_rng(0)
    n = 64
    obs = rng.integers(0, 256, size=(n, 3, 30, 40), dtype=np.uint8)
    rows = np.arange(n)
    data = TrainData(obs, rng.integers(0, 5, n), np.zeros(n, np.float32), np.ones(n, bool),
                     -np.ones(n, np.int64), rows[:48], rows[48:])  # fmt: skip
    model, train = configs(filter="exp", epochs=1, batch_size=16)
    trainer = Trainer(data, model, train, gamma=0.99)
    assert trainer.obs.dtype == torch.uint8  # kept small; scaled inside the network
    assert trainer.fit(tmp_path).epochs == 1


def test_bad_filter_and_empty_split_are_refused():
    data = classification_data(n=50)
    model, train = configs(filter="softmax")
    with pytest.raises(GuidepipeError, match="model.filter"):
        Trainer(data, model, train, gamma=0.99)
    data.val_idx = data.val_idx[:0]
    model, train = configs()
    with pytest.raises(GuidepipeError, match="val_fraction"):
        Trainer(data, model, train, gamma=0.99)


def test_corrupted_checkpoint_is_a_clear_error(tmp_path):
    bad = tmp_path / "best.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(GuidepipeError, match="corrupted or truncated"):
        load_checkpoint(bad)
    with pytest.raises(GuidepipeError, match="does not exist"):
        load_checkpoint(tmp_path / "missing.pt")


class _RunsCode:
    def __reduce__(self):  # what a hostile .pt does when unpickled
        return (Path.touch, (Path(self.marker),))


def test_a_checkpoint_that_would_run_code_is_refused_unrun(tmp_path):
    """torch.load(weights_only=False) unpickled anything: a .pt from elsewhere ran its code on load."""
    payload = _RunsCode()
    payload.marker = str(tmp_path / "ran")
    torch.save({"format": "guidepipe-checkpoint", "x": payload}, tmp_path / "hostile.pt")
    with pytest.raises(
        GuidepipeError, match="not a guidepipe checkpoint: it holds objects other than weights"
    ):
        load_checkpoint(tmp_path / "hostile.pt")
    assert not (tmp_path / "ran").exists()


def test_a_checkpoint_folder_reads_its_best_pt(tmp_path):
    """The CLI took a folder; from Python it was 'does not exist'."""
    data, _ = mixed_quality_data(n=120)
    result = Trainer(data, *configs(filter="none", epochs=1), gamma=0.99).fit(tmp_path / "ck")
    assert load_checkpoint(tmp_path / "ck")["epoch"] == load_checkpoint(result.best_path)["epoch"]
    (tmp_path / "empty").mkdir()
    with pytest.raises(GuidepipeError, match="is a folder without a best.pt"):
        load_checkpoint(tmp_path / "empty")
    from guidepipe.agents.learned import LearnedAgent
    from guidepipe.env.params import EnvParams

    # last.pt's policy is the last epoch's raw weights, not the averaged best: it played unnoticed
    with pytest.raises(GuidepipeError, match="is a resume file .* Play best.pt beside it"):
        LearnedAgent.from_checkpoint(result.last_path, EnvParams())


def test_divergence_is_a_clear_error(tmp_path):
    data = classification_data(n=100)
    data.obs[:] = np.float32(1e38)  # overflows the first layer
    model, train = configs(filter="none", epochs=1)
    with pytest.raises(GuidepipeError, match="diverged in epoch 1"):
        Trainer(data, model, train, gamma=0.99).fit(tmp_path)


def test_the_kept_policy_is_the_warmed_up_average_of_the_weights(tmp_path):
    data = classification_data(n=300)
    model, train = configs(filter="none", epochs=1, ema=0.9, batch_size=300)  # 240 train rows: 1 update
    trainer = Trainer(data, model, train, gamma=0.99)
    start = [p.detach().clone() for p in trainer.policy.parameters()]
    result = trainer.fit(tmp_path)
    decay = min(0.9, 2.0 / 11.0)  # warm-up: (1 + updates) / (10 + updates) after the first update
    for s, trained, kept in zip(
        start, trainer.policy.parameters(), trainer.averaged.parameters(), strict=True
    ):
        torch.testing.assert_close(kept, decay * s + (1 - decay) * trained)
    best = load_checkpoint(result.best_path)["policy"]
    assert all(torch.equal(best[k], v) for k, v in trainer.averaged.state_dict().items())

    model, plain = configs(filter="none", epochs=1, ema=0.0)
    trainer = Trainer(data, model, plain, gamma=0.99)
    assert trainer.averaged is trainer.policy  # ema 0: the trained weights are the kept ones
    with pytest.raises(GuidepipeError, match="train.ema=1.0"):
        Trainer(data, *configs(filter="none", ema=1.0), gamma=0.99)


def test_keyframes_are_the_rows_where_the_demonstrator_changed_its_action(tmp_path):
    # two episodes: actions 1 1 2 2 0 | 3 3; each episode's first row has no previous action
    actions = np.array([1, 1, 2, 2, 0, 3, 3])
    nxt = np.array([1, 2, 3, 4, -1, 6, -1])
    rows = np.arange(7)
    data = TrainData(
        np.eye(7, dtype=np.float32), actions, np.zeros(7, np.float32), nxt < 0, nxt, rows, rows
    )  # fmt: skip
    model, train = configs(filter="none", keyframe_weight=10.0)
    trainer = Trainer(data, model, train, gamma=0.99)
    assert trainer.changed.tolist() == [False, False, True, False, True, False, False]
    runs = []
    for weight in (1.0, 10.0, 1.0):
        model, train = configs(filter="none", keyframe_weight=weight, epochs=1)
        trained = Trainer(data, model, train, gamma=0.99)
        trained.fit(tmp_path / f"kf-{len(runs)}")
        runs.append(_weights(trained))
    assert all(torch.equal(a, b) for a, b in zip(runs[0], runs[2], strict=True))
    assert not all(torch.equal(a, b) for a, b in zip(runs[0], runs[1], strict=True))  # the weights act


def test_training_accuracy_is_the_kept_policys_on_the_training_rows(tmp_path):
    data = classification_data(n=600)
    model, train = configs(filter="none", epochs=3, ema=0.99)
    trainer = Trainer(data, model, train, gamma=0.99)
    history = trainer.fit(tmp_path).history
    with torch.no_grad():
        predicted = trainer.averaged(torch.from_numpy(data.obs[data.train_idx])).argmax(1).numpy()
    expected = float((predicted == data.actions[data.train_idx]).mean())
    assert history[-1]["train_acc"] == pytest.approx(expected)
    # the running figure over the epoch's batches is the trained network's, kept beside it
    assert 0.0 <= history[-1]["train_acc_running"] <= 1.0
    assert history[-1]["train_acc"] != history[-1]["train_acc_running"]


def test_an_interrupted_fit_leaves_no_best_pt_in_its_run_dir(tmp_path):
    """best.pt was written at each better epoch, so an interrupted run's folder held one that
    evaluate played as a finished model; it is written when training ends."""
    model, train = configs(filter="none", epochs=3)

    def stop_after_first(metrics):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        Trainer(classification_data(n=300), model, train, gamma=0.99).fit(tmp_path, on_epoch=stop_after_first)
    assert (tmp_path / "last.pt").exists() and not (tmp_path / "best.pt").exists()


def test_a_checkpoint_read_back_and_saved_again_has_the_same_bytes(tmp_path):
    """A resumed run keeps state dicts read from last.pt; saved, they gave other bytes than a fresh
    run's (pickle refers back to a string object it wrote, and those were other objects)."""
    from guidepipe.algos.checkpoint import atomic_save

    model, train = configs(filter="exp", epochs=1)
    trainer = Trainer(classification_data(n=300), model, train, gamma=0.99)
    trainer.fit(tmp_path / "run")
    atomic_save(trainer.checkpoint(best=True), tmp_path / "a.pt")
    trainer.best_policy = load_checkpoint(tmp_path / "a.pt")["policy"]  # as resume() sets it
    atomic_save(trainer.checkpoint(best=True), tmp_path / "b.pt")
    assert (tmp_path / "a.pt").read_bytes() == (tmp_path / "b.pt").read_bytes()
