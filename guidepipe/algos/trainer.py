"""One training loop for BC and AFBC (BC is AFBC with filter weight 1), with checkpoints and resume.

Per update (AFBC): a TD step of the critic ``Q(s,.)`` against a Polyak-averaged target network on
the SARSA target ``r + gamma * Q_target(s', a')`` (no bootstrap on terminal or last rows), then the
actor step ``mean(-f(A) log pi(a|s))`` with ``A = Q(s,a) - sum pi(a'|s) Q(s,a')`` and ``f`` the exp
or binary filter. BC skips the critic and uses ``f = 1``.

Speed: the whole observation array is one tensor on the device and batches are index gathers
with a permutation from a seeded numpy Generator, so there is no DataLoader and no per-row python.
Reproducibility: same seed, same weights; ``last.pt`` holds everything (weights, optimizers, target
network, RNG states, early-stopping state, the best weights so far) so a resumed run ends with
exactly the weights an uninterrupted run ends with. After each epoch the kept policy (the weight
average) is scored on unmirrored training rows (train_acc) and validation rows (val_acc); the
running accuracy of the trained network over the epoch's mirrored batches is train_acc_running.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from guidepipe.algos.checkpoint import FORMAT, VERSION, atomic_save, load_checkpoint
from guidepipe.algos.device import pick_device
from guidepipe.algos.losses import (
    advantage,
    bc_loss,
    binary_filter,
    critic_td_loss,
    exp_filter,
    keyframe_weights,
    normalized_advantage,
)
from guidepipe.algos.networks import make_critic, make_policy
from guidepipe.algos.train_data import TrainData
from guidepipe.errors import GuidepipeError

FILTERS = ("none", "exp", "binary")
MAX_IN_MEMORY = 6 * 2**30  # bytes of observations we are willing to hold as one tensor
TRAIN_PROBE = 8192  # training rows the per-epoch training accuracy is measured on


@dataclass
class FitResult:
    best_val_acc: float
    best_epoch: int
    epochs: int
    stopped_early: bool
    best_path: Path
    last_path: Path
    history: list[dict] = field(default_factory=list)


class Trainer:
    """Networks, optimizers and the update step; ``fit`` runs epochs with early stopping."""

    def __init__(self, data: TrainData, model: Any, train: Any, gamma: float, meta: dict | None = None):
        if model.filter not in FILTERS:
            raise GuidepipeError(
                f"model.filter={model.filter!r} is not a filter; use one of {', '.join(FILTERS)} "
                "(none is plain BC)."
            )
        if len(data.train_idx) == 0 or len(data.val_idx) == 0:
            raise GuidepipeError(
                f"the dataset has {len(data.train_idx)} training and {len(data.val_idx)} validation rows; "
                "both splits must be non-empty (collect more games or set preprocess.val_fraction "
                "between 0 and 1, then run guidepipe preprocess again)."
            )
        self.model_cfg, self.train_cfg, self.gamma, self.meta = model, train, float(gamma), meta or {}
        self.device = pick_device(train.device)
        torch.manual_seed(train.seed)
        self.rng = np.random.default_rng(train.seed)
        shape = tuple(data.obs.shape[1:])
        self.obs_shape, self.obs_dtype = shape, str(data.obs.dtype)
        self.policy = make_policy(shape, list(model.hidden)).to(self.device)
        self.policy_opt = self._adam(self.policy, train.lr)
        # The policy that is validated, kept and played: a Polyak average of the trained weights
        # (train.ema), or the trained network itself when train.ema is 0.
        self.ema = float(train.ema)
        self.keyframe = float(train.keyframe_weight)  # loss weight of rows where the action changed
        if not 0.0 <= self.ema < 1.0:
            raise GuidepipeError(
                f"train.ema={self.ema} must be in [0, 1) (0 turns averaging off; e.g. 0.999)."
            )
        self.averaged = copy.deepcopy(self.policy).requires_grad_(False) if self.ema else self.policy
        self.updates = 0
        self.critic = self.target = self.critic_opt = None
        if model.filter != "none":
            # Its initialisation draws from a fork of torch's generator, so the mirrors drawn later
            # are BC's: BC and each critic width train on the same augmented batches.
            with torch.random.fork_rng(devices=[]):
                self.critic = make_critic(shape, int(model.critic_width)).to(self.device)
            self.target = copy.deepcopy(self.critic).requires_grad_(False)
            self.critic_opt = self._adam(self.critic, model.critic_lr)
        self._load_data(data)
        self._load_symmetries()
        self.epoch, self.best_val_acc, self.best_epoch, self.bad_epochs = 0, -1.0, 0, 0
        self.stopped = False
        self.history: list[dict] = []
        self.best_policy = copy.deepcopy(self.policy.state_dict())
        self.best_critic = copy.deepcopy(self.critic.state_dict()) if self.critic is not None else None

    def _adam(self, net: torch.nn.Module, lr: float) -> torch.optim.Optimizer:
        # fused Adam: one kernel per step instead of a python loop over parameters
        wd = float(self.train_cfg.weight_decay)
        return torch.optim.Adam(net.parameters(), lr=float(lr), weight_decay=wd, fused=True)

    def _load_data(self, data: TrainData) -> None:
        if data.obs.nbytes > MAX_IN_MEMORY:
            raise GuidepipeError(
                f"the observations take {data.obs.nbytes / 2**30:.1f} GiB, more than the "
                f"{MAX_IN_MEMORY / 2**30:.0f} GiB training holds in memory; use a smaller representation "
                "(e.g. repr.pixel_width/pixel_height) or fewer games (collect.games)."
            )
        # one copy into memory (a memmap is read-only and would be read page by page per batch)
        obs = np.array(data.obs, dtype=np.uint8 if data.obs.dtype == np.uint8 else np.float32)
        dev = self.device
        self.obs = torch.from_numpy(obs).to(dev)
        self.actions = torch.from_numpy(data.actions.astype(np.int64)).to(dev)
        self.rewards = torch.from_numpy(data.rewards.astype(np.float32)).to(dev)
        nxt = data.next_index.astype(np.int64)
        done = data.terminal.astype(bool) | (nxt < 0)
        self.done = torch.from_numpy(done.astype(np.float32)).to(dev)
        # a timed-out game's last row has no recorded future: no TD target (the critic leaves it out)
        self.has_target = torch.from_numpy(data.terminal.astype(bool) | (nxt >= 0)).to(dev)
        rows = np.arange(len(nxt))
        self.next_index = torch.from_numpy(np.where(nxt < 0, rows, nxt)).to(dev)  # done rows: any row
        self.train_idx, self.val_idx = data.train_idx.astype(np.int64), data.val_idx.astype(np.int64)
        # Training accuracy is the kept policy's on these rows, spread evenly over the training split
        # (all of them up to TRAIN_PROBE): the same network and unmirrored rows as validation's.
        spread = np.linspace(0, len(self.train_idx) - 1, min(len(self.train_idx), TRAIN_PROBE))
        self.train_probe = self.train_idx[np.unique(spread.round().astype(np.int64))]
        previous = np.full(len(nxt), -1, dtype=np.int64)
        has_next = nxt >= 0
        previous[nxt[has_next]] = data.actions[has_next]
        changed = (previous >= 0) & (previous != data.actions)  # the demonstrator changed course here
        self.changed = torch.from_numpy(changed).to(dev)

    def _load_symmetries(self) -> None:
        """Mirror symmetries for augmentation (train.augment), when the representation has them."""
        from guidepipe.representations.symmetry import symmetries

        found = symmetries(self.meta.get("representation", {})) if self.train_cfg.augment else None
        self.sym = None
        if found:
            dev = self.device
            self.sym = (
                torch.from_numpy(np.stack([s[0] for s in found]).astype(np.int64)).to(dev),
                torch.from_numpy(np.stack([s[1] for s in found]).astype(np.float32)).to(dev),
                torch.from_numpy(np.stack([s[2] for s in found]).astype(np.int64)).to(dev),
            )

    def _batch(self, rows: torch.Tensor, mirror: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
        """Observations and actions of ``rows``, each mirrored by its symmetry index ``mirror``."""
        obs, actions = self.obs[rows], self.actions[rows]
        if mirror is None:
            return obs, actions
        index, sign, action_map = self.sym
        return torch.gather(obs, 1, index[mirror]) * sign[mirror], action_map[mirror, actions]

    def weights(self, adv: torch.Tensor) -> torch.Tensor:
        if self.model_cfg.normalize_advantage:
            adv = normalized_advantage(adv)
        if self.model_cfg.filter == "exp":
            return exp_filter(adv, float(self.model_cfg.beta), float(self.model_cfg.w_max))
        return binary_filter(adv)

    def update(self, idx: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """One gradient step on the rows ``idx``; returns (actor loss, critic loss, weights, correct)."""
        # One random mirror per sample (the same for its next state), drawn from torch's saved RNG.
        mirror = (
            None if self.sym is None else torch.randint(len(self.sym[0]), (len(idx),), device=self.device)
        )
        obs, actions = self._batch(idx, mirror)
        logits = self.policy(obs)
        weights, critic_loss = None, torch.zeros((), device=self.device)
        if self.critic is not None:
            q = self.critic(obs)
            with torch.no_grad():
                next_obs, next_actions = self._batch(self.next_index[idx], mirror)
                q_next = self.target(next_obs).gather(1, next_actions[:, None]).squeeze(1)
            critic_loss = critic_td_loss(
                q, q_next, actions, self.rewards[idx], self.done[idx], self.gamma, self.has_target[idx]
            )
            self.critic_opt.zero_grad(set_to_none=True)
            critic_loss.backward()
            self.critic_opt.step()
            tau = float(self.model_cfg.target_update)
            torch._foreach_lerp_(list(self.target.parameters()), list(self.critic.parameters()), tau)
            weights = self.weights(advantage(q.detach(), logits.detach(), actions))
        # the filter's weights (logged below) times the keyframe weights (train.keyframe_weight)
        loss_weights = weights
        if self.keyframe != 1.0:
            extra = keyframe_weights(self.changed[idx], self.keyframe)
            loss_weights = extra if weights is None else weights * extra
        loss = bc_loss(logits, actions, loss_weights)
        self.policy_opt.zero_grad(set_to_none=True)
        loss.backward()
        self.policy_opt.step()
        self.updates += 1
        if self.ema:
            # warm-up as in TF's ExponentialMovingAverage: short runs are not dominated by the initial weights
            decay = min(self.ema, (1.0 + self.updates) / (10.0 + self.updates))
            torch._foreach_lerp_(
                list(self.averaged.parameters()), list(self.policy.parameters()), 1.0 - decay
            )
        if weights is None:
            weights = torch.ones_like(self.rewards[idx])
        correct = (logits.detach().argmax(1) == actions).sum()
        return loss.detach(), critic_loss.detach(), weights, correct

    def train_epoch(self, on_batch: Callable[[int, int], None] | None = None) -> dict:
        perm = self.rng.permutation(self.train_idx)
        bs = int(self.train_cfg.batch_size)
        n_batches = -(-len(perm) // bs)
        if self.train_cfg.max_updates_per_epoch > 0:
            n_batches = min(n_batches, int(self.train_cfg.max_updates_per_epoch))
        perm_t = torch.from_numpy(perm).to(self.device)
        sums = torch.zeros(5, device=self.device)  # loss, critic loss, weight, filtered, correct
        rows, start = 0, time.perf_counter()
        self.policy.train()
        for b in range(n_batches):
            idx = perm_t[b * bs : (b + 1) * bs]
            loss, closs, w, correct = self.update(idx)
            n = len(idx)
            sums += torch.stack([loss * n, closs * n, w.sum(), (w < 1e-3).sum(), correct.float()])
            rows += n
            if on_batch is not None and (b % 25 == 0 or b == n_batches - 1):
                on_batch(b + 1, n_batches)
        seconds = time.perf_counter() - start
        s = (sums / rows).tolist()
        out = {"loss": s[0], "train_acc_running": s[4], "mean_weight": s[2], "filtered_share": s[3]}
        if self.critic is not None:
            out["critic_loss"] = s[1]
        return out | {"epoch_seconds": seconds, "updates_per_s": n_batches / max(seconds, 1e-9)}

    def validate(self) -> dict:
        """The kept policy's accuracy on the training rows (a fixed spread of them) and on validation."""
        val_acc, val_loss = self._score(self.val_idx)
        return {"train_acc": self._score(self.train_probe)[0], "val_acc": val_acc, "val_loss": val_loss}

    @torch.no_grad()
    def _score(self, rows_np: np.ndarray, chunk: int = 4096) -> tuple[float, float]:
        """Accuracy and mean negative log-likelihood of the kept (averaged) policy on ``rows_np``."""
        self.averaged.eval()
        idx = torch.from_numpy(rows_np).to(self.device)
        correct, nll = 0.0, 0.0
        for i in range(0, len(idx), chunk):
            rows = idx[i : i + chunk]
            logits, actions = self.averaged(self.obs[rows]), self.actions[rows]
            correct += float((logits.argmax(1) == actions).sum())
            nll += float(bc_loss(logits, actions)) * len(rows)
        return correct / len(idx), nll / len(idx)

    def fit(
        self,
        run_dir: Path,
        mirror_dir: Path | None = None,
        on_epoch: Callable[[dict], None] | None = None,
        on_batch: Callable[[int, int], None] | None = None,
    ) -> FitResult:
        """Train until ``train.epochs`` or early stopping; ``last.pt`` is also written to ``mirror_dir``."""
        run_dir = Path(run_dir)
        patience = int(self.train_cfg.patience)
        while self.epoch < int(self.train_cfg.epochs) and not self.stopped:
            metrics = self.train_epoch(on_batch) | self.validate()
            self.epoch += 1
            _check_finite(metrics, self.epoch)
            metrics["epoch"] = self.epoch
            if metrics["val_acc"] > self.best_val_acc:
                self.best_val_acc, self.best_epoch, self.bad_epochs = metrics["val_acc"], self.epoch, 0
                self.best_policy = copy.deepcopy(self.averaged.state_dict())
                if self.critic is not None:
                    self.best_critic = copy.deepcopy(self.critic.state_dict())
            else:
                self.bad_epochs += 1
            self.stopped = patience > 0 and self.bad_epochs >= patience
            self.history.append(metrics)
            last = self.checkpoint(best=False)
            for folder in [run_dir] + ([Path(mirror_dir)] if mirror_dir else []):
                atomic_save(last, folder / "last.pt")
            if on_epoch is not None:
                on_epoch(metrics)
        # Written when training ends, not at each better epoch: a best.pt is a finished training (an
        # interrupted run's folder holds last.pt only, which evaluate refuses to play).
        atomic_save(self.checkpoint(best=True), run_dir / "best.pt")
        return FitResult(
            self.best_val_acc, self.best_epoch, self.epoch, self.stopped,
            run_dir / "best.pt", run_dir / "last.pt", list(self.history),
        )  # fmt: skip

    def checkpoint(self, best: bool) -> dict:
        """Everything needed to act (best) or to resume (last); both carry config and repr meta."""
        m = self.model_cfg
        ckpt = {
            "format": FORMAT,
            "version": VERSION,
            "model": {
                "name": str(m.name), "hidden": [int(h) for h in m.hidden], "critic_width": int(m.critic_width),
                "filter": str(m.filter), "beta": float(m.beta), "w_max": float(m.w_max),
            },
            "obs_shape": list(self.obs_shape),
            "obs_dtype": self.obs_dtype,
            "representation": self.meta.get("representation", {}),
            "config": self.meta.get("config", {}),
            "dataset": self.meta.get("dataset", {}),
            "epoch": self.best_epoch if best else self.epoch,
            "best_val_acc": self.best_val_acc,
            "policy": self.best_policy if best else self.policy.state_dict(),
            "averaged_policy": None if best or not self.ema else self.averaged.state_dict(),
            "critic": self.best_critic if best else (self.critic.state_dict() if self.critic else None),
        }  # fmt: skip
        if best:
            return ckpt
        return ckpt | {
            "critic_target": self.target.state_dict() if self.target is not None else None,
            "policy_opt": self.policy_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict() if self.critic_opt is not None else None,
            "best_policy": self.best_policy,
            "best_critic": self.best_critic,
            "state": {
                "best_epoch": self.best_epoch,
                "bad_epochs": self.bad_epochs,
                "stopped": self.stopped,
                "updates": self.updates,
            },
            "history": self.history,
            "rng": {"torch": torch.get_rng_state(), "numpy": self.rng.bit_generator.state},
        }

    def resume(self, path: Path) -> None:
        """Continue from a ``last.pt`` written by a trainer of the same model and data."""
        ckpt = load_checkpoint(path)
        if "policy_opt" not in ckpt:
            raise GuidepipeError(f"{path} is a best-weights checkpoint; resume needs a last.pt.")
        if ckpt["model"]["filter"] != self.model_cfg.filter or ckpt["obs_shape"] != list(self.obs_shape):
            raise GuidepipeError(
                f"{path} was trained with model.filter={ckpt['model']['filter']} on observations of shape "
                f"{ckpt['obs_shape']}; this run has {self.model_cfg.filter} and {list(self.obs_shape)}. "
                "Resume only the same configuration, or set train.resume=false to start afresh."
            )
        self.policy.load_state_dict(ckpt["policy"])
        if self.ema:
            if ckpt.get("averaged_policy") is None:
                raise GuidepipeError(
                    f"{path} was trained without train.ema, this run has train.ema={self.ema}; resume with the "
                    "same train.ema, or set train.resume=false to start afresh."
                )
            self.averaged.load_state_dict(ckpt["averaged_policy"])
        self.policy_opt.load_state_dict(ckpt["policy_opt"])
        if self.critic is not None:
            self.critic.load_state_dict(ckpt["critic"])
            self.target.load_state_dict(ckpt["critic_target"])
            self.critic_opt.load_state_dict(ckpt["critic_opt"])
        self.best_policy, self.best_critic = ckpt["best_policy"], ckpt["best_critic"]
        self.epoch, self.best_val_acc = int(ckpt["epoch"]), float(ckpt["best_val_acc"])
        state = ckpt["state"]
        self.best_epoch, self.bad_epochs, self.stopped = (
            state["best_epoch"],
            state["bad_epochs"],
            state["stopped"],
        )
        self.updates = int(state.get("updates", 0))
        self.history = list(ckpt["history"])
        torch.set_rng_state(ckpt["rng"]["torch"])
        self.rng.bit_generator.state = ckpt["rng"]["numpy"]


def _check_finite(metrics: dict, epoch: int) -> None:
    bad = {k: v for k, v in metrics.items() if not np.isfinite(v)}
    if bad:
        kept = (
            "the last good checkpoint is last.pt of the previous epoch"
            if epoch > 1
            else "nothing was kept: it diverged in its first epoch"
        )
        raise GuidepipeError(
            f"training diverged in epoch {epoch}: {', '.join(f'{k}={v}' for k, v in bad.items())}. "
            f"Lower train.lr (or model.critic_lr / model.beta for AFBC) and train again; {kept}."
        )
