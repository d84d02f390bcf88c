"""The pure losses against values worked out by hand on tiny tensors."""

from __future__ import annotations

import math

import pytest
import torch

from guidepipe.algos.losses import (
    advantage,
    bc_loss,
    binary_filter,
    critic_td_loss,
    exp_filter,
    normalized_advantage,
)
from guidepipe.algos.networks import make_critic, make_policy

LN = math.log


def test_bc_loss_is_the_negative_log_likelihood():
    # uniform logits: -log(1/5); logits (ln 2, 0, 0, 0, 0) on action 0: p = 2/6, -log p = ln 3
    logits = torch.tensor([[0.0] * 5, [LN(2), 0.0, 0.0, 0.0, 0.0]])
    actions = torch.tensor([3, 0])
    assert bc_loss(logits, actions).item() == pytest.approx((LN(5) + LN(3)) / 2, abs=1e-6)
    weighted = bc_loss(logits, actions, torch.tensor([2.0, 0.5]))
    assert weighted.item() == pytest.approx((2 * LN(5) + 0.5 * LN(3)) / 2, abs=1e-6)


def test_afbc_with_weight_one_gives_bc_gradients():
    torch.manual_seed(0)
    policy = make_policy((7,), [16])
    obs, actions = torch.randn(32, 7), torch.randint(0, 5, (32,))
    grads = []
    for weights in (None, torch.ones(32)):
        policy.zero_grad()
        bc_loss(policy(obs), actions, weights).backward()
        grads.append([p.grad.clone() for p in policy.parameters()])
    assert all(torch.equal(a, b) for a, b in zip(*grads, strict=True))


def test_critic_td_loss_by_hand():
    q = torch.tensor([[1.0, 2.0, 3.0, 4.0, 5.0], [0.0] * 5])
    actions = torch.tensor([2, 0])
    rewards = torch.tensor([1.0, -1.0])
    terminal = torch.tensor([False, True])
    q_next = torch.tensor([10.0, 7.0])  # the terminal row's next value must be ignored
    # targets: 1 + 0.5 * 10 = 6 and -1; errors 3 - 6 = -3 and 0 - (-1) = 1; mean square (9 + 1) / 2
    assert critic_td_loss(q, q_next, actions, rewards, terminal, gamma=0.5).item() == pytest.approx(5.0)


def test_critic_td_loss_leaves_out_rows_without_a_target():
    q = torch.tensor([[1.0, 2.0, 3.0, 4.0, 5.0], [0.0] * 5, [4.0] * 5])
    actions = torch.tensor([2, 0, 1])
    rewards = torch.tensor([1.0, -1.0, -0.01])
    terminal = torch.tensor([False, True, False])
    q_next = torch.tensor([10.0, 7.0, 0.0])
    has_target = torch.tensor([True, True, False])  # the third: a timed-out game's last row
    # the first two rows as above ((9 + 1) / 2); the third, whatever its error, counts for nothing
    loss = critic_td_loss(q, q_next, actions, rewards, terminal, 0.5, has_target)
    assert loss.item() == pytest.approx(5.0)


def test_critic_td_loss_does_not_backpropagate_into_the_target():
    q = torch.zeros(2, 5, requires_grad=True)
    q_next = torch.ones(2, requires_grad=True)
    loss = critic_td_loss(q, q_next, torch.tensor([0, 1]), torch.zeros(2), torch.zeros(2), 0.9)
    loss.backward()
    assert q_next.grad is None and q.grad is not None


def test_advantage_by_hand():
    q = torch.tensor([[1.0, 2.0, 3.0, 4.0, 5.0], [1.0, 2.0, 3.0, 4.0, 5.0]])
    # uniform policy: V = 3, A(4) = 2; policy (3/4, 1/4, 0, 0, 0): V = 0.75 + 0.5 = 1.25, A(1) = 0.75
    logits = torch.tensor([[0.0] * 5, [LN(3), 0.0, -1e9, -1e9, -1e9]])
    adv = advantage(q, logits, torch.tensor([4, 1]))
    assert adv.tolist() == pytest.approx([2.0, 0.75], abs=1e-6)


def test_exp_filter_is_clipped_and_carries_no_gradient():
    adv = torch.tensor([-1.0, 0.0, 1.0, 10.0, 1e4], requires_grad=True)
    w = exp_filter(adv, beta=1.0, w_max=20.0)
    assert w.tolist() == pytest.approx([math.exp(-1), 1.0, math.e, 20.0, 20.0], rel=1e-5)
    assert not w.requires_grad
    assert exp_filter(torch.tensor([1.0]), beta=2.0, w_max=100.0).item() == pytest.approx(
        math.exp(2), rel=1e-6
    )


def test_binary_filter_keeps_exactly_positive_advantages():
    adv = torch.tensor([-2.0, -1e-7, 0.0, 1e-7, 3.0], requires_grad=True)
    w = binary_filter(adv)
    assert w.tolist() == [0.0, 0.0, 0.0, 1.0, 1.0]
    assert not w.requires_grad


def test_networks_shapes_and_pixels_scaled_inside():
    assert make_policy((1082,), [512, 256])(torch.zeros(4, 1082)).shape == (4, 5)
    assert make_critic((12,), 128)(torch.zeros(3, 12)).shape == (3, 5)
    cnn = make_policy((3, 75, 100), [64])
    pixels = torch.full((2, 3, 75, 100), 255, dtype=torch.uint8)
    out = cnn(pixels)
    assert out.shape == (2, 5) and out.dtype == torch.float32
    assert torch.allclose(out, cnn(torch.ones(2, 3, 75, 100) * 255.0))


def test_normalized_advantage_by_hand():
    adv = torch.tensor([0.001, -0.001, 0.003, -0.003], requires_grad=True)
    out = normalized_advantage(adv)
    std = torch.tensor([0.001, -0.001, 0.003, -0.003]).std()
    assert torch.allclose(out, adv.detach() / std)
    assert not out.requires_grad
    assert out.std().item() == pytest.approx(1.0, abs=1e-5)
    assert torch.equal(
        normalized_advantage(torch.tensor([0.5])), torch.tensor([0.5])
    )  # one sample: unchanged


def test_keyframe_weights_weigh_the_rows_where_the_action_changed():
    from guidepipe.algos.losses import keyframe_weights

    changed = torch.tensor([False, True, False, True])
    assert keyframe_weights(changed, 10.0).tolist() == [1.0, 10.0, 1.0, 10.0]
    assert keyframe_weights(changed, 1.0).tolist() == [1.0, 1.0, 1.0, 1.0]
