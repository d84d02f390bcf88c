"""A policy trained by ``guidepipe train``, acting on a batch of games with one forward pass.

The checkpoint carries the representation metadata it was trained on; the representation is
rebuilt from that metadata (``guidepipe.representations.from_meta``), so evaluation computes
exactly the features training saw. Passing ``expected`` (the metadata of the representation the
caller means to use) refuses a checkpoint trained on another representation.

``greedy=True`` takes the most probable action; otherwise actions are sampled with a seeded
generator from ``pi^(1/temperature)`` (renormalised): temperature 1 is the policy itself, lower
values sharpen it toward argmax while keeping the randomness that gets it out of dead ends. The
defaults (sampling at temperature 0.5) are ``guidepipe evaluate``'s (conf/agent/default.yaml), so an
agent loaded from Python plays as the README's tables were measured.
``greedy=True`` with ``loop_breaking=True`` samples only in games that revisit the same robot and
human positions within the last few steps (the paper's policy-loop failure), and acts greedily
elsewhere. With ``repr.history`` the agent remembers the positions of earlier steps, so ``act``
must be called once per env step. ``shield_params`` (the env's rules; ``agent.pull_shield``) takes
the robot moves out of ``pi`` whose taut leash would start an unsafe follow run
(guidepipe.agents.pull_shield).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from guidepipe.agents.pull_shield import shield, unsafe_moves
from guidepipe.algos.checkpoint import load_checkpoint
from guidepipe.algos.device import pick_device
from guidepipe.algos.networks import make_policy
from guidepipe.env.params import EnvParams, State
from guidepipe.errors import GuidepipeError
from guidepipe.representations.history import PastPositions

LOOP_WINDOW = 12  # steps of position history kept per game for loop detection
LOOP_REVISITS = 2  # revisits of the current positions within the window that count as a loop


class LearnedAgent:
    """Greedy (or sampling) policy over a representation; ``act`` maps a State batch to (B,) actions."""

    def __init__(
        self,
        policy: torch.nn.Module,
        representation,
        device: str | torch.device = "cpu",
        greedy: bool = False,
        loop_breaking: bool = False,
        seed: int = 0,
        name: str = "learned",
        temperature: float = 0.5,
        shield_params: EnvParams | None = None,
    ) -> None:
        if not temperature > 0:
            raise GuidepipeError(
                f"agent.temperature={temperature} must be > 0 (1 samples the policy as trained, lower "
                "values sharpen it; agent.greedy=true takes the argmax)."
            )
        self.device = pick_device(str(device)) if isinstance(device, str) else device
        self.policy = policy.to(self.device).eval()
        self.representation = representation
        self.greedy, self.loop_breaking, self.seed, self.name = greedy, loop_breaking, seed, name
        self.temperature = float(temperature)
        self.shield_params = shield_params  # the rules the pull shield reads; None: no shield
        self.rng = np.random.default_rng(seed)
        self.loop_window: np.ndarray | None = None  # recent positions per game, for loop detection
        self.past = PastPositions(representation.options.history)
        self.source: dict = {}  # checkpoint, run and training dataset, when loaded from a checkpoint

    @classmethod
    def from_checkpoint(
        cls,
        path: str | Path,
        params: EnvParams,
        device: str = "cpu",
        greedy: bool = False,
        loop_breaking: bool = False,
        seed: int = 0,
        expected: dict | None = None,
        temperature: float = 0.5,
        pull_shield: bool = False,
    ) -> LearnedAgent:
        """Load ``best.pt``; with ``expected`` representation metadata, refuse a mismatch; with
        ``pull_shield``, shield its moves by the rules in ``params``."""
        from guidepipe.representations import check_compatible

        ckpt = load_checkpoint(path)
        if "policy_opt" in ckpt:  # last.pt: the last epoch's raw weights, not the averaged best kept
            raise GuidepipeError(
                f"{path} is a resume file (train.resume=true continues it): its policy is the last epoch's, "
                "not the one training kept. Play best.pt beside it, or the folder; a training stopped before "
                "its end has none until it is resumed to its end."
            )
        representation = _representation_of(ckpt, path, params)
        if expected is not None:
            _refuse_mismatch(path, ckpt["representation"], expected, check_compatible)
        policy = make_policy(ckpt["obs_shape"], ckpt["model"]["hidden"])
        policy.load_state_dict(ckpt["policy"])
        name = ckpt["model"]["name"]
        if ckpt["model"]["filter"] != "none":
            name = f"{name}-{ckpt['model']['critic_width']}"
        agent = cls(
            policy,
            representation,
            device,
            greedy,
            loop_breaking,
            seed,
            name=name,
            temperature=temperature,
            shield_params=params if pull_shield else None,
        )
        dataset = ckpt.get("dataset", {}).get("name", "?")
        collect = ckpt.get("config", {}).get("collect", {}).get("name", "?")
        agent.source = {
            "checkpoint": str(path),
            "run": Path(path).parent.name,
            "dataset": dataset,
            "repr": representation.name,
            "collect": collect,
        }
        return agent

    def reset(self, state: State) -> None:
        """Start of a suite: fresh sampling generator and empty loop history."""
        self.rng = np.random.default_rng(self.seed)
        self.loop_window = None
        self.past.reset(state)

    @torch.no_grad()
    def probabilities(self, state: State) -> np.ndarray:
        """pi(.|s) for every game of the batch, (B, 5), given the positions seen at earlier steps."""
        past = self.past.get(state) if self.past.history else None
        live = ~np.asarray(state.done, dtype=bool)
        if live.all():
            features = self.representation(state, past)
        else:  # a finished game's move is ignored: no features for it (about half a suite's rows)
            rep = self.representation
            features = np.zeros((state.batch_size, *rep.shape), dtype=rep.dtype)
            if live.any():
                features[live] = rep(state.take(live), None if past is None else past[live])
        # the network still sees the whole batch: the same shapes give the live rows the same numbers
        obs = torch.from_numpy(np.ascontiguousarray(features)).to(self.device)
        probs = torch.softmax(self.policy(obs), dim=1).cpu().numpy().astype(np.float64)
        if self.shield_params is None:
            return probs
        # the env's rules, not the features' pull flags: those hold the training data's geometry
        unsafe = np.zeros(probs.shape, dtype=bool)  # a finished game's move is ignored: nothing to test
        if live.any():
            unsafe[live] = unsafe_moves(self.shield_params, state if live.all() else state.take(live))
        return shield(probs, unsafe)

    def act(self, state: State) -> np.ndarray:
        """One action per game; called once per env step (the motion history advances here)."""
        probs = self.probabilities(state)
        self.past.push(state)
        greedy = probs.argmax(axis=1)
        sampled = _sample(sharpen(probs, self.temperature), self.rng)
        if not self.greedy:
            return sampled
        if self.loop_breaking:
            return np.where(self._in_loop(state), sampled, greedy)
        return greedy

    def _in_loop(self, state: State) -> np.ndarray:
        """Games whose current robot+human positions appeared LOOP_REVISITS times in the window."""
        pos = np.concatenate([np.asarray(state.robot), np.asarray(state.human)], axis=1)
        if self.loop_window is None or len(self.loop_window) != len(pos):
            self.loop_window = np.full((len(pos), LOOP_WINDOW, pos.shape[1]), np.nan)
        seen = np.all(np.abs(self.loop_window - pos[:, None, :]) < 1e-6, axis=2).sum(axis=1)
        self.loop_window = np.concatenate([self.loop_window[:, 1:], pos[:, None, :]], axis=1)
        return seen >= LOOP_REVISITS


def checkpoint_representation(path: str | Path, params: EnvParams):
    """The representation a checkpoint was trained on, rebuilt for ``params`` (the gym env's features)."""
    return _representation_of(load_checkpoint(path), path, params)


def _representation_of(ckpt: dict, path: str | Path, params: EnvParams):
    from guidepipe.representations import from_meta

    meta = ckpt.get("representation") or {}
    if not meta:
        raise GuidepipeError(f"checkpoint {path} has no representation metadata; train it again.")
    representation = from_meta(meta, params)
    if list(representation.shape) != list(ckpt["obs_shape"]):
        raise GuidepipeError(
            f"checkpoint {path} was trained on observations of shape {ckpt['obs_shape']}, but its "
            f"representation '{meta.get('name')}' now gives {list(representation.shape)}; train it again."
        )
    return representation


def sharpen(probs: np.ndarray, temperature: float) -> np.ndarray:
    """``probs ** (1 / temperature)`` renormalised per row (temperature 1: unchanged)."""
    if temperature == 1.0:
        return probs
    logp = np.log(np.maximum(probs, 1e-300)) / temperature
    p = np.exp(logp - logp.max(axis=1, keepdims=True))
    return p / p.sum(axis=1, keepdims=True)


def _sample(probs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One action per row from its probabilities (inverse CDF with one uniform per game)."""
    cdf = np.cumsum(probs, axis=1)
    u = rng.random((len(probs), 1)) * cdf[:, -1:]
    return np.minimum((u > cdf).sum(axis=1), probs.shape[1] - 1)


def _refuse_mismatch(path, meta: dict, expected: dict, check_compatible) -> None:
    """The representations' own comparison, with the checkpoint named in the message."""
    try:
        check_compatible(meta, expected)
    except GuidepipeError as err:
        raise GuidepipeError(
            f"checkpoint {path} was trained on representation '{meta.get('name')}' {meta.get('shape')} "
            f"and cannot act on '{expected.get('name')}' {expected.get('shape')}: {err} Train a policy "
            f"for this representation (guidepipe train repr={expected.get('name')}) or pass the repr= "
            "the checkpoint was trained with."
        ) from None
