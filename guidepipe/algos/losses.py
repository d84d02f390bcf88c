"""Pure loss functions of BC and AFBC (DESIGN.md section 6); each is unit-tested by hand.

Shapes: ``logits`` and ``q`` are (B, 5); ``actions`` is (B,) int64; everything else is (B,).
BC is AFBC with filter weight 1: ``bc_loss(logits, actions)`` equals
``bc_loss(logits, actions, torch.ones(B))``.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F


def bc_loss(logits: torch.Tensor, actions: torch.Tensor, weights: torch.Tensor | None = None) -> torch.Tensor:
    """Mean of ``-w * log pi(a|s)``; without weights, the plain negative log-likelihood."""
    nll = F.cross_entropy(logits, actions, reduction="none")
    if weights is None:
        return nll.mean()
    return (weights * nll).mean()


def critic_td_loss(
    q: torch.Tensor,
    q_next_target: torch.Tensor,
    actions: torch.Tensor,
    rewards: torch.Tensor,
    terminal: torch.Tensor,
    gamma: float,
    has_target: torch.Tensor | None = None,
) -> torch.Tensor:
    """Mean squared TD error of ``Q(s,a)`` against ``r + gamma * (1 - terminal) * q_next_target``.

    ``q_next_target`` is the target network's value of the next state, (B,): the trainer passes
    ``Q_target(s', a')`` of the dataset's next action (a SARSA target, which never bootstraps from
    actions the data does not contain). ``terminal`` is 1 where the game ended (nothing follows).
    ``has_target`` (bool, (B,)) leaves out rows without a target: a timed-out game's last row has a
    future the data did not record, and taking it as terminal would value it as a free end.
    """
    q_taken = q.gather(1, actions[:, None]).squeeze(1)
    not_done = 1.0 - terminal.float()
    target = rewards + gamma * not_done * q_next_target.detach()
    if has_target is None:
        return F.mse_loss(q_taken, target)
    squared = torch.where(has_target, (q_taken - target) ** 2, 0.0)
    return squared.sum() / has_target.sum().clamp(min=1)


def advantage(q: torch.Tensor, logits: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
    """``A(s,a) = Q(s,a) - sum_a' pi(a'|s) Q(s,a')`` with ``pi = softmax(logits)``."""
    q_taken = q.gather(1, actions[:, None]).squeeze(1)
    value = (torch.softmax(logits, dim=1) * q).sum(dim=1)
    return q_taken - value


def normalized_advantage(adv: torch.Tensor) -> torch.Tensor:
    """Advantages in units of their batch standard deviation (no gradient).

    With step rewards of -0.01, raw advantages are about 1e-3 and ``exp(beta * A)`` is 1 for any
    sensible beta: the filter would keep everything. Scaling by the spread makes beta meaningful.
    """
    adv = adv.detach()
    return adv / (adv.std() + 1e-8) if adv.numel() > 1 else adv


def exp_filter(adv: torch.Tensor, beta: float, w_max: float) -> torch.Tensor:
    """``min(exp(beta * A), w_max)``, detached (the filter is a weight, not a path for gradients)."""
    # clamping the exponent first avoids inf for large advantages; same value as clamping after
    return torch.exp(torch.clamp(beta * adv.detach(), max=math.log(w_max)))


def binary_filter(adv: torch.Tensor) -> torch.Tensor:
    """``1[A > 0]`` as floats, detached."""
    return (adv.detach() > 0).float()


def keyframe_weights(changed: torch.Tensor, weight: float) -> torch.Tensor:
    """``weight`` where the demonstrator changed its action from the previous step, else 1.

    Consecutive actions are so alike that "repeat what the scene says you just did" predicts most
    rows; weighting the rows where the demonstrator changed course counters that copycat shortcut
    (keyframe-focused imitation, Wen et al. 2021).
    """
    return torch.where(changed, torch.full_like(changed, weight, dtype=torch.float32), 1.0)
