"""Named learned agents (``bc``, ``afbc-256``) as config variants: one place maps a name to the
model section that trains it, so ``all`` trains and ``evaluate`` finds the same checkpoint."""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf, open_dict

from guidepipe.errors import GuidepipeError

PLAN_SUFFIX = "+plan"  # NAME+plan: the learned agent NAME with lookahead (guidepipe.agents.lookahead)


def split_name(name: str) -> tuple[str, bool]:
    """``afbc-256+plan`` -> (``afbc-256``, True); names without the suffix are returned unchanged."""
    name = str(name)
    return (name[: -len(PLAN_SUFFIX)], True) if name.endswith(PLAN_SUFFIX) else (name, False)


def agent_name(cfg: DictConfig) -> str:
    """The name of the agent a config trains: ``bc`` or ``afbc-<critic width>``."""
    return "bc" if cfg.model.filter == "none" else f"afbc-{cfg.model.critic_width}"


def with_model(cfg: DictConfig, name: str) -> DictConfig:
    """A copy of ``cfg`` whose model section trains agent ``name``; other model keys are kept."""
    kind, _, width = name.partition("-")
    variant = OmegaConf.create(OmegaConf.to_container(cfg, resolve=False))
    OmegaConf.set_struct(variant, True)
    with open_dict(variant):
        if kind == "bc" and not width:
            variant.model.name, variant.model.filter = "bc", "none"
        elif kind == "afbc" and width.isdigit():
            variant.model.name, variant.model.critic_width = "afbc", int(width)
            if variant.model.filter == "none":
                variant.model.filter = "exp"
        else:
            raise GuidepipeError(
                f"'{name}' is not a learned agent name; use bc or afbc-<critic width> such as afbc-256."
            )
    return variant


def with_repr(cfg: DictConfig, repr_name: str) -> DictConfig:
    variant = OmegaConf.create(OmegaConf.to_container(cfg, resolve=False))
    variant.repr.name = repr_name
    return variant
