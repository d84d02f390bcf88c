"""Where stage outputs live and how they are addressed: config sections, hashes, the command that makes them.

``data/raw/<collect.name>/`` holds one raw dataset per name; its manifest records the hash of the
config sections that made it (collect, collect_env, human; for scripted games also the simulator's
version, ``stages.collect.raw_config``). ``data/processed/<collect.name>-<repr.name>-<hash>/`` is
addressed by the hash of the collect, collect_env, human, repr and preprocess sections and the
features' schema version, so any stage can find a processed dataset from its config alone.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import os
import re
import shlex
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

RAW_SECTIONS = ("collect", "collect_env", "collect_human")
PROCESSED_SECTIONS = ("collect", "collect_env", "collect_human", "repr", "preprocess")
# Addresses and manifests name the collection's human ``human``, as before it had a section of its own
# (``human`` was the collection's and the evaluation's human at once): data and models made then are
# addressed as they were.
HASHED_NAME = {"collect_human": "human"}
# The yaml group that holds each section's defaults (for rebuilding a command outside a Hydra run).
GROUP_OF = {
    "collect": "collect", "collect_env": "env", "human": "human", "collect_human": "human", "repr": "repr",
    "preprocess": "preprocess", "model": "model", "train": "train", "paths": "paths",
}  # fmt: skip
DEFAULT_CHOICE = {
    "collect": "scripted", "collect_env": "recordings", "human": "epsilon_follow",
    "collect_human": "epsilon_follow", "repr": "lidar",
    "preprocess": "default", "model": "afbc", "train": "default", "paths": "default",
}  # fmt: skip


def sections(cfg: DictConfig, names: tuple[str, ...]) -> dict[str, Any]:
    out = {name: OmegaConf.to_container(cfg[name], resolve=True) for name in names}
    if "collect" in out and out["collect"].get("source") == "import" and "paths" in cfg:
        # (a checkpoint's stored config has no paths: its path was stored canonical)
        out["collect"]["path"] = canonical_input(cfg, out["collect"]["path"])
    importing = "collect" in out and out["collect"].get("source") == "import"
    if importing:  # the importer reads the folder and the count; the scripted games' keys address nothing
        out["collect"], env = import_held(out["collect"], out.get("collect_env"))
        if env is not None:
            out["collect_env"] = env
    if "collect_human" in out and importing:  # recorded games have no human model; features use none
        out["collect_human"] = schema_defaults("collect_human")
    if "collect_human" in out:  # the human of the collected games plays on collect_env
        out["collect_human"] = resolved_human(out["collect_human"], cfg.collect_env.step_size)
    if "repr" in out:
        out["repr"] = used_repr_options(out["repr"])
        if pull_rules_moved(cfg):
            out["repr"]["pull_rules"] = "collect_human"
    if "collect_env" in out:  # read by no stage that makes data: scripted games end at collect.max_steps
        out["collect_env"]["max_steps"] = schema_defaults("collect_env")["max_steps"]
    return {HASHED_NAME.get(name, name): value for name, value in out.items()}


def schema_defaults(section: str) -> dict[str, Any]:
    """A section of the typed schema's defaults (a copy: callers may change it)."""
    return copy.deepcopy(_all_schema_defaults()[section])


@functools.cache
def _all_schema_defaults() -> dict[str, Any]:  # building the schema takes ~40 ms: once per process
    from guidepipe.config import GuidepipeConfig

    return OmegaConf.to_container(OmegaConf.structured(GuidepipeConfig), resolve=True)


ADDED_OFF = ("pull_safety",)
# The collect keys of scripted games, which an import does not read, as conf/collect/import.yaml sets
# them (max_steps the schema's): held there in an import's addresses, so that setting one (collect.seed=1)
# neither imports, preprocesses nor trains again, and the default import's addresses stay as they were.
IMPORT_UNREAD = {"seed": 0, "obstacle_counts": [], "max_steps": 1000, "skills": []}
# Likewise collect_env's map sampling (conf/env/recordings.yaml's values): an import's maps are its
# files'. An import on another collect_env (env@collect_env=paper) got new addresses by it (session 23).
IMPORT_UNREAD_ENV = {"n_obstacles": 6, "obstacle_min": 30.0, "obstacle_max": 100.0}


def import_held(collect: dict, collect_env: dict | None) -> tuple[dict, dict | None]:
    """An import's collect and collect_env sections with the keys it does not read held (above),
    in their own order."""
    held_env = (
        None if collect_env is None else {k: IMPORT_UNREAD_ENV.get(k, v) for k, v in collect_env.items()}
    )
    return {k: IMPORT_UNREAD.get(k, v) for k, v in collect.items()}, held_env


def pull_rules_moved(cfg: DictConfig) -> bool:
    """Whether ``cfg``'s pull flags simulate a scripted human of other rules than the defaults. Until
    session 23 the flags read the default rules whatever the human, so these features and models are
    addressed apart from the ones made then (the default human's, the same as before, keep theirs)."""
    repr_, collect, human = cfg.get("repr"), cfg.get("collect"), cfg.get("collect_human")
    if repr_ is None or not repr_.get("pull_safety") or collect is None or human is None:
        return False
    if collect.get("source") == "import":  # recorded games' features read the default rules
        return False
    step = cfg["collect_env"]["step_size"]
    rules = resolved_human(
        OmegaConf.to_container(human, resolve=True) if isinstance(human, DictConfig) else human, step
    )
    default = resolved_human(schema_defaults("collect_human"), step)
    return any(rules[k] != default[k] for k in ("follow_steps", "taut_margin"))


def used_repr_options(options: dict) -> dict:
    """The repr section with the options its representation does not read (``repr.n_rays`` of world
    features) at their schema defaults, so they address nothing: setting one made the same features
    and models again under new names. Defaults, not dropped, so addresses made before stay as they were."""
    from guidepipe.representations import REGISTRY, options_read

    name = options.get("name")
    if name not in REGISTRY:
        return options
    read = {"name", *options_read(name, options)}
    defaults = schema_defaults("repr")
    used = {k: (v if k in read or k not in defaults else defaults[k]) for k, v in options.items()}
    # Switches newer than the addresses made before them address nothing while off.
    return {k: v for k, v in used.items() if not (k in ADDED_OFF and not v)}


def resolved_human(human: dict, step_size: float) -> dict:
    """The human section with ``taut_margin: null`` as the value it stands for (``step_size / 4``), so
    an address names the rules, whichever way they were spelt."""
    if human.get("taut_margin") is None:
        return {**human, "taut_margin": step_size / 4}
    return human


def canonical_input(cfg: DictConfig, path: str) -> str:
    """An imported folder under paths.shared as the default config spells it (``../shared/datasets/
    ...``), whatever the spelling of paths.shared (``/work/shared/``, ``../main/../shared``, a
    symlink); any other folder as given, ``.`` and ``..`` folded (relative paths stay relative, so
    an address does not depend on the checkout's location). The files' own content hash (manifest
    ``input_hash``) says whether they changed."""
    from guidepipe.config import PathsConfig

    folder = Path(os.path.realpath(resolve_input(cfg, path)))
    shared = Path(os.path.realpath(resolve_input(cfg, cfg.paths.shared)))
    if folder == shared or shared in folder.parents:
        return os.path.normpath(os.path.join(PathsConfig.shared, folder.relative_to(shared).as_posix()))
    return os.path.normpath(path)


def digest(obj: Any, n: int = 12) -> str:
    """Short sha256 of a JSON-able object (sorted keys, so dict order does not matter)."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:n]


def source_tags(sources) -> dict[str, str]:
    """The ``dataset``, ``repr`` and ``collect`` tags of runs that played or report learned agents: those
    of the checkpoints that played (results.json's ``learned_agents``), not of the config, which a named
    checkpoint (``+agent.checkpoints.NAME=``) need not match; several are joined with commas."""
    tags = {}
    for key in ("dataset", "repr", "collect"):
        found = sorted({str(source.get(key, "")) for source in sources} - {"", "?"})
        if found:
            tags[key] = ",".join(found)
    return tags


def dataset_tags(cfg: DictConfig) -> dict[str, str]:
    """The config's processed dataset as runs are tagged with it: its folder name and the hash of its
    config sections (meta.json's ``config_hash``, which train runs read)."""
    return {"dataset": processed_dir(cfg).name, "dataset_hash": digest(sections(cfg, PROCESSED_SECTIONS))}


def raw_dir(cfg: DictConfig) -> Path:
    return Path(cfg.paths.root) / cfg.paths.raw / cfg.collect.name


def processed_dir(cfg: DictConfig) -> Path:
    # The features' schema version is part of the address: changed feature code never reuses old features.
    from guidepipe.representations.base import SCHEMA_VERSION

    h = digest({**sections(cfg, PROCESSED_SECTIONS), "features_schema": SCHEMA_VERSION})
    return Path(cfg.paths.root) / cfg.paths.processed / f"{cfg.collect.name}-{cfg.repr.name}-{h}"


def resolve_input(cfg: DictConfig, path: str) -> Path:
    """A relative input path (e.g. collect.path) is taken relative to paths.root."""
    p = Path(path)
    return p if p.is_absolute() else Path(cfg.paths.root) / p


def _top(override: str) -> str:
    key = override.lstrip("+~").split("=", 1)[0]
    return key.split("@", 1)[1] if "@" in key else re.split(r"[.]", key)[0]


def hydra_overrides() -> list[str] | None:
    """The command line's overrides inside a Hydra run; None outside one (tests, API use)."""
    try:
        from hydra.core.hydra_config import HydraConfig

        return list(HydraConfig.get().overrides.task)
    except (ValueError, ImportError):  # not inside a Hydra run (tests, API use)
        return None


HYDRA_SYNTAX = r"[,()\[\]{}:=' \"\\]|^\s|\s$"  # what Hydra's override grammar reads as syntax in a value


def _format(value: Any) -> str:
    if isinstance(value, dict):
        return "{" + ",".join(f"{k}:{_format(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ",".join(_format(v) for v in value) + "]"
    if isinstance(value, str) and (value == "" or re.search(HYDRA_SYNTAX, value)):
        return "'" + value.replace("'", "\\'") + "'"  # Hydra's quoted string (a quote inside escaped)
    return str(value)


def shell_word(override: str) -> str:
    """``override`` as one shell word: as it is when safe, else in double quotes (which keep Hydra's
    inner single quotes readable), else in shlex's single quotes."""
    if shlex.quote(override) == override:
        return override
    if not re.search(r'["$`\\!]', override):
        return f'"{override}"'
    return shlex.quote(override)


def _flat(d: dict, prefix: str) -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
    return out


def describe_changes(old: dict, new: dict, limit: int = 5) -> str:
    """``collect.games: 100 -> 4; ...`` for the leaves that differ between two section dicts."""
    shown = {hashed: name for name, hashed in HASHED_NAME.items()}  # the keys a user sets
    a, b = (_flat({shown.get(k, k): v for k, v in d.items()}, "") for d in (old, new))
    diffs = [
        f"{k}: {a.get(k, '(absent)')} -> {b.get(k, '(absent)')}"
        for k in sorted(set(a) | set(b))
        if a.get(k) != b.get(k)
    ]
    more = f" and {len(diffs) - limit} more" if len(diffs) > limit else ""
    return "; ".join(diffs[:limit]) + more


def _choice(cfg: DictConfig, name: str, conf: Path) -> str:
    """The yaml of the section's group that ``cfg`` most likely started from."""
    guess = {"collect": cfg.collect.source, "preprocess": "default", "paths": "default"}.get(name)
    guess = guess if guess is not None else cfg[name].get("name", "")
    return guess if (conf / GROUP_OF[name] / f"{guess}.yaml").is_file() else DEFAULT_CHOICE[name]


def load_group(conf: Path, group: str, choice: str) -> dict:
    """A group yaml as a dict, with the same-group defaults it lists merged in first."""
    node = OmegaConf.to_container(OmegaConf.load(conf / group / f"{choice}.yaml"))
    merged = OmegaConf.create({})
    for parent in node.pop("defaults", []):
        if isinstance(parent, str) and parent != "_self_":
            merged = OmegaConf.merge(merged, load_group(conf, group, parent))
    return OmegaConf.to_container(OmegaConf.merge(merged, node))


def _interpolated(cfg: DictConfig, value: Any) -> Any:
    """``${key}`` as ``cfg``'s value of key; other values unchanged."""
    if isinstance(value, str) and value.startswith("${") and value.endswith("}"):
        return OmegaConf.select(cfg, value[2:-1], default=value)
    return value


def _rebuilt_overrides(cfg: DictConfig, names: tuple[str, ...]) -> list[str]:
    """Group choices and key overrides that turn conf/ defaults into ``cfg`` (for the named sections)."""
    conf = Path(os.environ.get("GUIDEPIPE_CONF", Path(__file__).resolve().parents[2] / "conf"))
    out = []
    for name in (*names, "paths"):
        group, choice = GROUP_OF[name], _choice(cfg, name, conf)
        if choice != DEFAULT_CHOICE[name]:
            out.append(f"{name}={choice}" if group == name else f"{group}@{name}={choice}")
        base = _flat(load_group(conf, group, choice), f"{name}.")
        # a default that points at another key (seed: ${seed}) stands for that key's value here
        base = {k: _interpolated(cfg, v) for k, v in base.items()}
        current = _flat(OmegaConf.to_container(cfg[name], resolve=True), f"{name}.")
        out += [f"{k}={_format(v)}" for k, v in current.items() if k not in base or base[k] != v]
    return out


def command(stage: str, cfg: DictConfig, names: tuple[str, ...], without: tuple[str, ...] = ()) -> str:
    """The exact ``guidepipe <stage> ...`` command line that makes this config's output for ``stage``;
    overrides of the keys ``without`` are left out (for a command the caller completes with its own)."""
    overrides = hydra_overrides()
    if overrides is None:
        overrides = _rebuilt_overrides(cfg, names)
    keep = [o for o in overrides if _top(o) in (*names, "paths", "experiment")]  # experiments set any section
    keep = [o for o in keep if o.lstrip("+~").split("=", 1)[0] not in without]
    return " ".join(["guidepipe", stage, *(shell_word(o) for o in keep)])
