"""The one-paragraph messages for a config Hydra refused to compose: an override its grammar cannot
read, a launcher plugin that is not installed, a misspelt key (with the nearest real one)."""

from __future__ import annotations

import re
from pathlib import Path


def config_message(stage: str, err: Exception, overrides: list[str], conf: Path) -> str:
    """One paragraph for a failed compose: what Hydra refused and how to fix it."""
    texts, seen = [], err
    while seen is not None:  # Hydra wraps the informative OmegaConf error as the cause
        texts.append(str(seen))
        seen = seen.__cause__
    lines = [ln.strip() for t in texts for ln in t.splitlines()]
    detail = " ".join(ln for ln in lines if ln and not ln.startswith(("object_type", "To append")))
    detail = re.sub(r" reference_type=\S+", "", detail)  # schema class names say nothing to a user
    detail = re.sub(r" Config search path:.*", "", detail)  # where Hydra looked: noise here
    missing = _missing_launcher(stage, detail)
    if missing:
        return missing
    unparsed = _unparsable(overrides)
    if unparsed:  # a value with Hydra syntax in it (a comma, brackets, a colon...): not a key problem
        key, _, value = unparsed.partition("=")
        detail = detail.split(" See https")[0]  # Hydra repeats its reason after the link
        return (
            f"guidepipe {stage}: the configuration was refused before any work: Hydra could not read the "
            f"override {unparsed} ({detail}). Hydra reads , ( ) [ ] {{ }} : = and quotes in a value as its own "
            f"syntax (a comma makes a sweep); quote the value inside the override, e.g. \"{key}='{value}'\" "
            "from a shell, or use a value (a folder name) without those characters."
        )
    if "Ambiguous value for argument" in detail:  # Hydra's own message already names the three fixes
        return f"guidepipe {stage}: the configuration was refused before any work: {detail}"
    groups = _groups(conf)
    added = [
        o for o in overrides if o.startswith("+") and o.lstrip("+").split("=")[0].split("@")[0] in groups
    ]
    if added and "Multiple values for" in detail:  # Hydra's advice there is for a defaults list, not the CLI
        plain = added[0].lstrip("+")
        return (
            f"guidepipe {stage}: the configuration was refused before any work: {added[0]} adds a config group "
            f"that the defaults already choose from. Drop the +: `guidepipe {stage} {plain}`."
        )
    unknown = re.search(r"Key '[^']+' not in '[^']+' full_key: (\S+)", detail)
    key = unknown.group(1).rstrip(".") if unknown else None  # a top-level key ends the sentence
    if key in groups - _sections():  # conf/experiment/X.yaml without its package line
        return (
            f"guidepipe {stage}: the configuration was refused before any work: a file of conf/{key}/ set keys "
            f"under `{key}`, which is no section of the configuration ({detail}). A file that sets keys of "
            f"other sections, as an experiment does, needs `# @package _global_` as its first line (see "
            f"conf/experiment/smoke.yaml)."
        )
    near = _nearest_key(stage, key, overrides, conf) if key else None
    detail += f" (did you mean {near}?)" if near and near != key else ""
    in_file = re.match(r"In '([\w/.-]+)'", detail)  # the key was set in a conf/ file, not on the command line
    if in_file:
        return (
            f"guidepipe {stage}: the configuration was refused before any work: {detail}. Fix the key in "
            f"{conf / in_file.group(1)}.yaml (`guidepipe {stage} --help` lists every key with its default value)."
        )
    return (
        f"guidepipe {stage}: the configuration was refused before any work: {detail}. "
        f"Check the spelling and type of the key (`guidepipe {stage} --help` lists every key with its "
        "default value; add a new key with +key=value only if the stage reads it)."
    )


# Launcher plugins that are optional installs: Hydra's config name prefix -> module, pip extra.
LAUNCHER_PLUGINS = {"submitit_": ("hydra_plugins.hydra_submitit_launcher", "slurm")}


def _unparsable(overrides: list[str]) -> str | None:
    """The first override Hydra's grammar cannot read, if any."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = OverridesParser.create()
    for item in overrides:
        try:
            parser.parse_overrides([item])
        except Exception:  # OverrideParseException, or a HydraException from a function call in the value
            return item
    return None


def _missing_launcher(stage: str, detail: str) -> str | None:
    """The message for a launcher whose Hydra plugin is not installed (hydra/launcher=slurm without
    hydra-submitit-launcher): Hydra only says it cannot load its config, and "check the spelling"
    sent users looking for a typo in a correct command."""
    named = re.findall(r"'hydra/launcher/(\w+)'", detail)  # slurm.yaml names submitit_slurm
    for prefix, (module, extra) in LAUNCHER_PLUGINS.items():
        plugin = next((n for n in named if n.startswith(prefix)), None)
        if plugin and not _installed(module):
            return (
                f"guidepipe {stage}: the configuration was refused before any work: the launcher "
                f"needs Hydra's {plugin} plugin, which is not installed here. Install it with "
                f"`pip install -e '.[{extra}]'` in the checkout (into the environment guidepipe runs "
                "in), or leave hydra/launcher out to run the jobs one after another on this machine."
            )
    return None


def _installed(module: str) -> bool:
    import importlib.util

    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:  # its parent package is missing too
        return False


def _nearest_key(stage: str, key: str, overrides: list[str], conf: Path) -> str | None:
    """The real key most like a misspelt one (``collect.gmaes`` -> ``collect.games``), if any is close.

    Called inside the failed compose's Hydra context; the config is composed again from the group
    choices of ``overrides`` (``collect=import``), whose keys are what the user could have meant.
    """
    from hydra import compose as hydra_compose
    from omegaconf import OmegaConf

    from guidepipe.config_checks import all_keys, nearest_key

    groups = _groups(conf)  # `epoch=3` is no group choice
    choices = [o for o in overrides if "=" in o and o.split("=", 1)[0].split("@")[0] in groups]
    hydra_key = key.split(".")[0] == "hydra"  # Hydra's own keys are matched among themselves only
    for chosen in (choices, []):  # without the choices when one of them holds the misspelt key
        try:
            cfg = hydra_compose(
                "config", overrides=[f"stage={stage}", *chosen], return_hydra_config=hydra_key
            )
            break
        except Exception:  # a bad group choice: no suggestion rather than a second error
            cfg = None
    if cfg is None:
        return None
    keys = all_keys(OmegaConf.to_container(cfg, resolve=False))
    return nearest_key(key, [k for k in keys if (k.split(".")[0] == "hydra") == hydra_key])


def _sections() -> set[str]:
    """The top-level keys of the typed configuration (``env``, ``train``, ...)."""
    import dataclasses

    from guidepipe.config import GuidepipeConfig

    return {f.name for f in dataclasses.fields(GuidepipeConfig)}


def _groups(conf: Path) -> set[str]:
    """The config groups of ``conf`` (its folders: env, human, experiment, ...)."""
    return {p.name for p in conf.iterdir() if p.is_dir()}
