"""Hydra's own flags that print the composed config instead of running it (``--cfg job``): told
apart from the overrides, and refused in the combinations Hydra does not accept."""

from __future__ import annotations

from guidepipe.errors import ConfigError

# Hydra's own flags that print the composed config instead of running (``--cfg job``), passed to it.
HYDRA_VALUE_FLAGS = ("--cfg", "-c", "--package", "-p")
HYDRA_FLAGS = ("--resolve",)


def split_hydra_flags(args: list[str]) -> tuple[list[str], list[str]]:
    """(Hydra's printing flags with their values, the rest): ``--cfg job`` is no override."""
    flags, rest, i = [], [], 0
    while i < len(args):
        head = args[i].split("=", 1)[0]
        if head in HYDRA_VALUE_FLAGS and "=" not in args[i] and i + 1 < len(args):
            flags += args[i : i + 2]
            i += 2
            continue
        (flags if head in (*HYDRA_VALUE_FLAGS, *HYDRA_FLAGS) else rest).append(args[i])
        i += 1
    return flags, rest


def check_printing(stage: str, flags: list[str], multirun: bool) -> None:
    """Hydra's printing flags in the combinations Hydra accepts, else a one-line refusal (its own
    errors were tracebacks, or named an argument the user never typed)."""
    if not flags:
        return
    names = [f.split("=", 1)[0] for f in flags if f.startswith("-")]
    values = [flags[i + 1] for i, f in enumerate(flags[:-1]) if f in ("--cfg", "-c")]
    values += [f.split("=", 1)[1] for f in flags if f.startswith("--cfg=")]
    if not {"--cfg", "-c"} & set(names):
        raise ConfigError(
            f"{' and '.join(dict.fromkeys(names))} only work with --cfg: `guidepipe {stage} --cfg job --resolve` "
            "prints the composed config with its values resolved."
        )
    if any(v not in ("job", "hydra", "all") for v in values) or len(values) != names.count(
        "--cfg"
    ) + names.count("-c"):
        raise ConfigError(
            f"--cfg takes job, hydra or all: `guidepipe {stage} --cfg job` prints the composed config."
        )
    packages = [flags[i + 1] for i, f in enumerate(flags[:-1]) if f in ("--package", "-p")]
    packages += [f.split("=", 1)[1] for f in flags if f.split("=", 1)[0] in ("--package", "-p") and "=" in f]
    _check_hydra_section(stage, values, names, packages)
    if multirun:
        raise ConfigError(
            f"--cfg prints one composed config and -m runs a sweep; drop -m to print the config "
            f"(`guidepipe {stage} --cfg job key=value` for one value of the sweep)."
        )


def _check_hydra_section(stage: str, values: list[str], names: list[str], packages: list[str]) -> None:
    """What of Hydra's own section cannot be printed: ``--cfg hydra`` shows it without the paths.*
    keys its run and sweep dirs are made of, and a sweep's job number exists only in a sweep; Hydra
    answered both with a traceback."""
    leaves = [
        p
        for p in packages
        if p.split(".")[:2] in (["hydra", "run"], ["hydra", "sweep"]) and p.count(".") >= 2
    ]
    hydra_packages = [p for p in packages if p == "hydra" or p.startswith("hydra.")]
    if hydra_packages and not {"hydra", "all"} & set(values):
        raise ConfigError(
            f"-p {hydra_packages[0]} names a key of Hydra's section, which --cfg job does not print: "
            f"`guidepipe {stage} --cfg all -p {hydra_packages[0]}` prints it."
        )
    if "hydra.sweep.subdir" in packages:
        raise ConfigError(
            "hydra.sweep.subdir is each sweep job's number, which exists only in a sweep (-m), and --cfg "
            f"runs none: `guidepipe {stage} --cfg all -p hydra.sweep` prints it as written."
        )
    if "hydra" in values and ("--resolve" in names or leaves):
        raise ConfigError(
            "--cfg hydra prints Hydra's section without the paths.* keys its run and sweep dirs are made "
            f"of, so it cannot resolve them: `guidepipe {stage} --cfg all --resolve -p hydra` prints the "
            f"section resolved, `guidepipe {stage} --cfg all -p hydra.run.dir` the run dir."
        )
