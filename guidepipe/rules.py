"""The machinery of the config's range checks: a ``Rule`` (a key, a predicate, the allowed range in
words), builders for the common ranges, and ``violations``, which applies a table of rules to a
composed config. The table itself is ``guidepipe.validation.RULES``.

A rule's key may step into every entry of a list with ``[]`` (``collect.skills[].weight``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf


@dataclass(frozen=True)
class Rule:
    """``key`` must satisfy ``ok(value, parent)``; ``allowed`` completes "it must be ..."."""

    key: str  # dotted path; ``[]`` stands for every entry of a list
    ok: Callable[[Any, Any], bool]  # (value, the node holding it) -> allowed?
    allowed: str | Callable[[Any], str]  # words, or words from the node holding the value
    when: Callable[[DictConfig], bool] | None = None  # the rule applies only when this holds
    choice: bool = False  # a set of names rather than a numeric range (changes the wording)


def is_number(value: Any, integer: bool) -> bool:
    if isinstance(value, bool):
        return False
    if integer:
        return isinstance(value, int)
    return isinstance(value, int | float) and math.isfinite(value)


def _kind(integer: bool) -> str:
    return "an integer" if integer else "a number"


def _why(what: str) -> str:
    return f" ({what})" if what else ""


def at_least(key: str, low: float, what: str = "", integer: bool = False, **kw) -> Rule:
    return Rule(
        key,
        lambda v, _: is_number(v, integer) and v >= low,
        f"{_kind(integer)} >= {low}{_why(what)}",
        **kw,
    )


def finite(key: str, what: str = "") -> Rule:
    """Any number but NaN and +-inf (a weight whose sign is the user's to choose)."""
    return Rule(key, lambda v, _: is_number(v, False), f"a finite number{_why(what)}")


def above(key: str, low: float, what: str = "", integer: bool = False, **kw) -> Rule:
    return Rule(
        key, lambda v, _: is_number(v, integer) and v > low, f"{_kind(integer)} > {low}{_why(what)}", **kw
    )


def without_repeats(key: str, why: str) -> Rule:
    """A list whose entries are all different (``why``: what one entry stands for)."""
    return Rule(
        key, lambda v, _: len(set(map(str, v))) == len(v), f"a list without repeats ({why})", choice=True
    )


def within(
    key: str, low: float, high: float, what: str = "", low_open: bool = False, high_open: bool = False
) -> Rule:
    def ok(v, _):
        if not is_number(v, False):
            return False
        return (v > low if low_open else v >= low) and (v < high if high_open else v <= high)

    brackets = f"{'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"
    return Rule(key, ok, f"a number in {brackets}{_why(what)}")


def one_of(key: str, choices: tuple[str, ...], what: str = "", **kw) -> Rule:
    return Rule(key, lambda v, _: v in choices, f"one of {', '.join(choices)}{_why(what)}", choice=True, **kw)


def every_entry(key: str, low: int, what: str = "", non_empty: bool = False) -> Rule:
    """A list of integers, each >= ``low`` (and at least one entry if ``non_empty``)."""

    def ok(v, _):
        entries = list(v)
        return (bool(entries) or not non_empty) and all(is_number(x, True) and x >= low for x in entries)

    prefix = "a non-empty list" if non_empty else "a list"
    return Rule(key, ok, f"{prefix} of integers, each >= {low}{_why(what)}")


def _shown(value: Any) -> str:
    if isinstance(value, DictConfig | ListConfig):
        value = OmegaConf.to_container(value, resolve=True)
    if isinstance(value, list):
        return "[" + ",".join(_shown(v) for v in value) + "]"
    return str(value)


def _lookup(cfg: DictConfig, key: str):
    """``(shown key, value, parent node)`` for every value ``key`` names (``[]``: each list entry)."""
    head, sep, rest = key.partition("[].")
    if not sep:
        parent_key, _, leaf = key.rpartition(".")
        parent = OmegaConf.select(cfg, parent_key) if parent_key else cfg
        if parent is not None and leaf in parent:
            yield key, parent[leaf], parent
        return
    for i, item in enumerate(OmegaConf.select(cfg, head) or []):
        yield from ((f"{head}[{i}].{k}", v, p) for k, v, p in _lookup(item, rest))


def violations(cfg: DictConfig, rules: tuple[Rule, ...]) -> list[str]:
    """One sentence per out-of-range value, in table order."""
    found = []
    for rule in rules:
        if rule.when is not None and not rule.when(cfg):
            continue
        for key, value, parent in _lookup(cfg, rule.key):
            if not rule.ok(value, parent):
                problem = "is not allowed" if rule.choice else "is out of range"
                allowed = rule.allowed(parent) if callable(rule.allowed) else rule.allowed
                found.append(f"{key}={_shown(value)} {problem}: it must be {allowed}")
    return found
