"""Config checks beyond ranges: keys no stage reads (with the nearest real key), a named accelerator
that is not here, and a ``paths.root`` that cannot be a folder. Each raises ConfigError (exit 2)."""

from __future__ import annotations

from typing import Any

from omegaconf import DictConfig, OmegaConf

from guidepipe.errors import ConfigError


def unknown_keys(cfg: DictConfig) -> list[str]:
    """Keys of ``cfg`` the typed schema does not have (added with ``+key=value``): no stage reads
    them, so a misspelt ``+train.epoch=3`` would otherwise pass silently. Free-form dict fields of
    the schema (``agent.checkpoints``) take any key; ``hydra`` is Hydra's own."""
    from guidepipe.config import GuidepipeConfig

    schema = OmegaConf.structured(GuidepipeConfig)
    found: list[str] = []

    def walk(node: DictConfig, reference: DictConfig, prefix: str) -> None:
        if reference._metadata.object_type in (None, dict):  # a plain dict field: any key
            return
        for key in node:
            path = f"{prefix}{key}"
            if key not in reference:
                found.append(path)
                continue
            child, ref = node._get_node(key), reference._get_node(key)
            if isinstance(child, DictConfig) and isinstance(ref, DictConfig):
                walk(child, ref, f"{path}.")

    walk(cfg, schema, "")
    return [k for k in found if k.split(".")[0] not in ("hydra", "stage")]  # stage: set by the CLI


def check_known_keys(cfg: DictConfig) -> None:
    """Raise ConfigError naming every key no stage reads, with the nearest real key."""
    found = unknown_keys(cfg)
    if not found:
        return
    stage = OmegaConf.select(cfg, "stage", default="STAGE")
    known = all_keys(OmegaConf.to_container(cfg, resolve=False))
    parts = []
    for key in found:
        near = nearest_key(key, [k for k in known if k not in found])
        parts.append(f"{key} (did you mean {near}?)" if near else key)
    raise ConfigError(
        f"{', '.join(parts)} {'is not a key' if len(found) == 1 else 'are not keys'} of the configuration: "
        f"added with +key=value, no stage reads {'it' if len(found) == 1 else 'them'}. Fix the spelling "
        f"and drop the + (`guidepipe {stage} --help` lists every key with its default); + is for "
        "agent.checkpoints.NAME=path."
    )


def nearest_key(key: str, known: list[str]) -> str | None:
    """The real key most like a misspelt one: the same but for dots and underscores
    (``hydra.rundir`` -> ``hydra.run.dir``), else at the same depth (``collect.gmaes`` -> ``collect.games``),
    else by its last part anywhere (``epoch`` -> ``train.epochs``; ``games`` -> ``collect.games or
    evaluate.games``), or None when nothing is close."""
    import difflib

    def squashed(k: str) -> str:
        return k.replace(".", "").replace("_", "").lower()

    joined = [k for k in known if squashed(k) == squashed(key)]  # hydra.rundir -> hydra.run.dir
    if joined:
        return joined[0]
    alike = [k for k in known if k.count(".") == key.count(".")]
    near = difflib.get_close_matches(key, alike, n=1)
    if near:
        return near[0]
    leaf = key.rsplit(".", 1)[-1]
    leaves = {k.rsplit(".", 1)[-1] for k in known}
    close = difflib.get_close_matches(leaf, sorted(leaves), n=1)
    matches = [k for k in known if close and k.rsplit(".", 1)[-1] == close[0]]
    return " or ".join(matches[:3]) if matches else None


def all_keys(node: Any, prefix: str = "") -> list[str]:
    if not isinstance(node, dict):
        return []
    keys = []
    for k, v in node.items():
        keys.append(f"{prefix}{k}")
        keys += all_keys(v, f"{prefix}{k}.")
    return keys


def check_device(cfg: DictConfig) -> None:
    """A named accelerator (train.device=cuda, cuda:1, mps) must exist here: refused at compose with
    exit 2, before any data is loaded (auto and cpu need no check, and no torch import)."""
    device = OmegaConf.select(cfg, "train.device", default="auto")
    if device in ("auto", "cpu"):
        return
    from guidepipe.algos.device import pick_device
    from guidepipe.errors import GuidepipeError

    try:
        pick_device(str(device))
    except GuidepipeError as err:
        raise ConfigError(str(err)) from None


def check_root(cfg: DictConfig) -> None:
    """paths.root must be a folder or makeable as one: under a file (paths.root=/dev/null), Hydra's
    run dir failed with a NotADirectoryError traceback."""
    from pathlib import Path

    root = Path(str(OmegaConf.select(cfg, "paths.root", default=".")))
    try:
        found = next(p for p in (root, *root.parents) if p.exists())  # "." or "/" at the latest
    except OSError as err:  # a parent that cannot be read
        raise ConfigError(
            f"paths.root={root} is not usable ({err}); set paths.root to a folder you can write."
        ) from None
    if not found.is_dir():
        raise ConfigError(
            f"paths.root={root} is not usable: {found} is a file, not a folder. Set paths.root to a folder "
            "(it is made when missing); every output goes under it."
        )


def check_interpolations(cfg: DictConfig, stage: str) -> None:
    """Every ``${...}`` of the config must resolve: one that names no key (``collect.name=x-${collect.sed}``),
    an unknown resolver or a loop was a traceback from the first stage that read the value."""
    from omegaconf.errors import OmegaConfBaseException

    try:
        OmegaConf.to_container(cfg, resolve=True)
    except OmegaConfBaseException as err:
        key = getattr(err, "full_key", None) or "a value"
        detail = " ".join(str(err).split("\n")[0].split())  # OmegaConf appends the key's path on new lines
        raise ConfigError(
            f"{key} cannot be resolved: {detail}. Fix the ${{...}} reference in the override or in the config "
            f"file that sets it (`guidepipe {stage} --help` lists every key; a reference names a key by its "
            "full dotted path, e.g. ${collect.seed})."
        ) from None
