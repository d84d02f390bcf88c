"""``guidepipe STAGE [-m] [key=value ...]``: compose conf/ with Hydra, then run one stage.

Overrides are validated against the typed schemas and the range table (guidepipe/validation.py)
before any work: a misspelt key, a wrong type or an out-of-range value exits with status 2 and a
one-paragraph message. Heavy libraries are imported lazily so ``guidepipe --help`` stays fast.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
from collections.abc import Iterator
from pathlib import Path

from guidepipe.errors import ConfigError, GuidepipeError
from guidepipe.hydra_flags import check_printing, split_hydra_flags
from guidepipe.stages import SECTIONS, STAGES, SUMMARIES

USAGE = "usage: guidepipe STAGE [-m|--multirun] [key=value ...]   (guidepipe STAGE --help shows its config)"


def conf_dir() -> Path:
    """conf/ of the checkout (editable install), or GUIDEPIPE_CONF (relative: to the current folder)."""
    env = os.environ.get("GUIDEPIPE_CONF")
    return Path(env).resolve() if env else Path(__file__).resolve().parents[1] / "conf"


def _check_conf_dir() -> None:
    folder = conf_dir()
    if not (folder / "config.yaml").is_file():
        which = (
            f"GUIDEPIPE_CONF={os.environ['GUIDEPIPE_CONF']}" if "GUIDEPIPE_CONF" in os.environ else "conf/"
        )
        raise ConfigError(
            f"{which} names {folder}, which holds no config.yaml: guidepipe composes its config from a copy "
            "of the checkout's conf/ folder. Point GUIDEPIPE_CONF at such a folder, or unset it to use the "
            "checkout's conf/."
        )


def print_help() -> None:
    print(USAGE + "\n\nstages:")
    for name, line in SUMMARIES.items():
        print(f"  {name:<11} {line}")
    print(
        "\nexamples:\n  guidepipe collect\n  guidepipe preprocess repr=lidar\n"
        "  guidepipe train model=afbc repr=lidar\n"
        "  guidepipe train -m model=afbc model.critic_width=128,256,512\n"
        "  guidepipe evaluate agent=baseline evaluate.suites=[0,1]"
    )


# Older spellings (the recordings' README uses them) -> the config keys they mean.
ALIASES = {"source": "collect", "import.path": "collect.path"}


def expand_aliases(overrides: list[str]) -> list[str]:
    """``source=import import.path=P`` -> ``collect=import collect.path=P``; other overrides unchanged."""
    out = []
    for item in overrides:
        key, sep, value = item.partition("=")
        out.append(f"{ALIASES[key]}={value}" if sep and key in ALIASES else item)
    return out


def _single_values(overrides: list[str]) -> list[list[str]]:
    """Override lists to validate: a sweep ``k=a,b`` is checked value by value."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(overrides)
    base = [o.input_line for o in parsed if not o.is_sweep_override()]
    variants = [base]
    for o in parsed:
        if o.is_sweep_override():
            key = o.get_key_element()
            variants += [base + [f"{key}={v}"] for v in o.sweep_string_iterator()]
    return variants


def compose(stage: str, overrides: list[str], multirun: bool = False, ranges: bool = True):
    """Compose and validate the config (keys, types, ranges); raises ConfigError with a one-paragraph message."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from guidepipe.config import register_configs
    from guidepipe.config_checks import check_device, check_interpolations, check_known_keys, check_root
    from guidepipe.config_messages import config_message
    from guidepipe.validation import check_ranges

    if stage not in STAGES:  # the config of no stage (``stage=trian``) composed, and ran nothing later
        raise ConfigError(f"unknown stage {stage!r}: compose takes one of {', '.join(STAGES)}.")
    register_configs()
    _check_conf_dir()
    outer = GlobalHydra.instance().hydra  # a caller's own Hydra context (a notebook's), put back after
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
            try:
                checks = _single_values(overrides) if multirun else [overrides]
                cfgs = [hydra_compose("config", overrides=[f"stage={stage}", *o]) for o in checks]
            except Exception as err:  # Hydra raises several exception types for bad overrides
                stop = interrupt_behind(err)
                if stop is not None:
                    raise stop from None
                raise ConfigError(config_message(stage, err, overrides, conf_dir())) from err
    finally:
        GlobalHydra.instance().clear()
        if outer is not None:
            GlobalHydra.instance().initialize(outer)
    for cfg in cfgs:  # a reference to no key (${collect.sed}) fails wherever it is first read
        check_interpolations(cfg, stage)
    check_known_keys(cfgs[0])  # a sweep's values share their keys
    for cfg in cfgs if ranges else ():  # every value of a sweep, before the first job starts
        check_ranges(cfg)
        check_device(cfg)
        check_root(cfg)
    return cfgs[0]


def show_stage_help(stage: str, overrides: list[str]) -> None:
    from omegaconf import OmegaConf

    cfg = compose(stage, overrides, ranges=False)  # help shows the values, even out-of-range ones
    print(f"guidepipe {stage}: {SUMMARIES[stage]}\n")
    sections = SECTIONS[stage] or [k for k in cfg if k != "stage"]
    print(OmegaConf.to_yaml({k: cfg[k] for k in sections}, resolve=False))
    if stage == "evaluate":
        print(
            "(model, train, repr, preprocess, collect, collect_env, collect_human and seed pick the checkpoint each\n"
            "learned agent name stands for, as `guidepipe train` addresses it: repeat train's overrides here.)\n"
        )
    groups = group_options(sections)
    if groups:
        print("Config groups (pick one as group=option):")
        print("\n".join(f"  {group}: {', '.join(options)}" for group, options in groups.items()) + "\n")
    example = next((k for k in sections if OmegaConf.is_dict(cfg[k])), sections[0])  # a section, not `seed`
    print("Override any key as key=value, e.g. " + f"`guidepipe {stage} {example}.<key>=<value>`.")


def group_options(sections: list[str]) -> dict[str, list[str]]:
    """The options of every config group among ``sections`` (conf/<group>/*.yaml) that offers a
    choice, and experiment's."""
    from guidepipe.data.keys import GROUP_OF

    found = {}
    for group in [*sections, "experiment"]:
        yaml_group = GROUP_OF.get(group, group)  # collect_env's options are env's: env@collect_env=...
        folder, label = conf_dir() / yaml_group, group if yaml_group == group else f"{yaml_group}@{group}"
        options = sorted(p.stem for p in folder.glob("*.yaml")) if folder.is_dir() else []
        if options and options != ["default"]:  # a group with one option offers no choice
            found[label] = options
    return found


DEBUG_ON = re.compile(r"\+*debug=(?i:true|yes|on|1)")  # an override asking for tracebacks


class Terminated(KeyboardInterrupt):
    """SIGTERM (``kill``, a scheduler cancelling the job) raised like Ctrl-C, so it gets the same clean-up."""


def _raise_terminated(signum, frame) -> None:
    raise Terminated


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """While the stage runs, SIGTERM raises Terminated: its default kills at once, which left the tmp
    dir of a half-written dataset (a 340 MB obs.npy) and an empty run dir behind. A handler someone
    else installed (a launcher's) is left alone, and so is SIGTERM outside the stage (an idle worker)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread() or (
        signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
    ):
        yield
        return
    signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def run_stage(cfg) -> dict:
    """Hydra task: build the tracker and call ``stages.<stage>.run``."""
    import importlib

    from guidepipe.tracking import make_tracker

    try:
        with _sigterm_as_interrupt():
            module = importlib.import_module(
                f"guidepipe.stages.{'all_stages' if cfg.stage == 'all' else cfg.stage}"
            )
            return module.run(cfg, make_tracker(cfg))
    except GuidepipeError as err:
        _remove_empty_run_dir(cfg.stage)  # debug or not: the traceback is the record, an empty run dir is not
        if cfg.debug:
            raise
        print(f"error: {err}", file=sys.stderr)
        sys.exit(err.exit_code)
    except KeyboardInterrupt as err:
        _remove_empty_run_dir(cfg.stage)
        if cfg.debug:
            raise
        exit_stopped(cfg.stage, err)


def interrupt_behind(err: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C that ``err`` was raised while handling, if any: OmegaConf's clean-up of a node
    half-built when Ctrl-C came fails with an AttributeError, which is no error of the config."""
    seen = set()
    while err is not None and id(err) not in seen:
        if isinstance(err, KeyboardInterrupt):
            return err
        seen.add(id(err))
        err = err.__context__
    return None


def _forget_unhandled_interrupt() -> None:
    """CPython 3.11 marks a Ctrl-C that left an ``exec`` of a string (dataclasses and namedtuples
    are made so, at import) as unhandled even when it is then caught, and ``python -m guidepipe``
    then ends by SIGINT (status -2) instead of our exit status. Clear that mark where it can be found."""
    import ctypes

    with contextlib.suppress(AttributeError, ValueError, OSError):  # other versions keep it elsewhere
        ctypes.c_int.in_dll(ctypes.pythonapi, "_Py_UnhandledKeyboardInterrupt").value = 0


def exit_stopped(stage: str, err: KeyboardInterrupt) -> None:
    """The one-line note of a command stopped by Ctrl-C or SIGTERM, and its exit status."""
    _forget_unhandled_interrupt()
    how = "terminated (SIGTERM)" if isinstance(err, Terminated) else "interrupted"
    print(
        f"\n{f'guidepipe {stage}'.strip()}: {how}. Every file is written whole or not at all, so what is "
        "there is complete; the same command again reuses it (a training continues from its last "
        "finished epoch with train.resume=true).",
        file=sys.stderr,
    )
    sys.exit(143 if isinstance(err, Terminated) else 130)  # 128 + the signal, as the shell reports it


def _remove_empty_run_dir(stage: str) -> None:
    """A failed run whose dir holds only Hydra's own files (.hydra/, the job log) leaves nothing:
    an empty run dir among real ones reads as a run that happened."""
    import shutil
    from pathlib import Path

    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized():
        return
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    if run_dir.is_dir() and all(p.name == ".hydra" or p.suffix == ".log" for p in run_dir.iterdir()):
        shutil.rmtree(run_dir, ignore_errors=True)
        stage_dir, runs = run_dir.parents[0], run_dir.parents[1]
        if (runs.name, stage_dir.name) != ("runs", stage):
            return  # hydra.run.dir elsewhere: its parents are the user's folders
        for parent in (stage_dir, runs):  # runs/<stage>/ and runs/ when this was their only run
            if parent.is_dir() and not any(parent.iterdir()):
                parent.rmdir()


def _hydra_run(stage: str, overrides: list[str], multirun: bool, flags: tuple[str, ...] = ()) -> None:
    import hydra

    from guidepipe.config import register_configs

    register_configs()
    task = hydra.main(config_path=str(conf_dir()), config_name="config", version_base="1.3")(run_stage)
    # Hydra's flags before the overrides: argparse does not resume the overrides after a flag
    sys.argv = ["guidepipe", *flags, *(["--multirun"] if multirun else []), f"stage={stage}", *overrides]
    try:
        with _sigterm_as_interrupt() if multirun else contextlib.nullcontext():  # the sweep's own process
            task()
    except BaseException as err:
        code = err.code if isinstance(err, SystemExit) else None
        ended = []
        if not isinstance(err, SystemExit) or code not in (0, None):
            from guidepipe.tracking import end_open_sweeps

            stopped = isinstance(err, KeyboardInterrupt) or code in (130, 143)
            ended = end_open_sweeps("KILLED" if stopped else "FAILED")
        if isinstance(err, KeyboardInterrupt) and multirun and not any(map(DEBUG_ON.fullmatch, overrides)):
            # Ctrl-C or SIGTERM reached the sweep's own process (joblib's workers ignore Ctrl-C and are
            # killed): the jobs' messages, not a traceback of joblib's wait loop
            how = "terminated (SIGTERM)" if isinstance(err, Terminated) else "interrupted"
            runs = " and their MLflow runs end KILLED" if any(info.get("local") for info in ended) else ""
            print(
                f"\nguidepipe {stage} -m: {how}. The jobs that finished are complete and the same command "
                f"reuses them; the stopped jobs left nothing half-written{runs}.",
                file=sys.stderr,
            )
            sys.exit(143 if isinstance(err, Terminated) else 130)
        raise


def main(argv: list[str] | None = None) -> None:
    stdout = sys.stdout
    args = list(sys.argv[1:] if argv is None else argv)
    try:  # from the first import on: a Ctrl-C at any moment after this gets the note, not a traceback
        from guidepipe.quiet_stdout import QuietWhenClosed

        with contextlib.suppress(AttributeError, OSError):
            stdout.fileno()  # a real stream (not a test's capture): quiet when its reader goes away
            sys.stdout = QuietWhenClosed(stdout)
        _main(args)
    except BrokenPipeError:
        # the reader of our output went away (`guidepipe train --help | head`): not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        sys.exit(0)
    except KeyboardInterrupt as err:
        _exit_interrupted(args, err)
    except Exception as err:
        stop = interrupt_behind(err)
        if stop is None or _debug_asked(args):
            raise
        _exit_interrupted(args, stop)
    finally:
        sys.stdout = stdout


def _debug_asked(args: list[str]) -> bool:
    return any(map(DEBUG_ON.fullmatch, args))


def _exit_interrupted(args: list[str], err: KeyboardInterrupt) -> None:
    """Ctrl-C before the stage runs (while Hydra composes the config) or after it: the stage's note,
    unless debug=true asks for the traceback."""
    if _debug_asked(args):
        raise err
    exit_stopped(args[0] if args and args[0] in STAGES else "", err)


# Stages that make or learn from the collected data: the env and human they read are collect_env and
# collect_human; env and human are what the agents are evaluated on and against.
COLLECTION_STAGES = ("collect", "preprocess", "train")
COLLECTION_SECTIONS = {"env": "collect_env", "human": "collect_human"}


def _note_unread_sections(stage: str, overrides: list[str]) -> None:
    """``env=mine`` or ``human=noisy`` sets what the agents are evaluated on; collect, preprocess and
    train read the collected games' (env@collect_env, human@collect_human): say so rather than
    ignore the override silently."""
    if stage not in COLLECTION_STAGES:
        return
    for section, collected in COLLECTION_SECTIONS.items():
        given = [o for o in overrides if re.match(rf"[+~]*{section}([.=])", o)]
        if not given:
            continue
        fix = " ".join(o.replace(f"{section}=", f"{section}@{collected}=", 1) if o.lstrip("+~").startswith(f"{section}=")
                       else o.replace(f"{section}.", f"{collected}.", 1) for o in given)  # fmt: skip
        what = (
            "env the agents are evaluated on"
            if section == "env"
            else "human the agents are evaluated against"
        )
        print(
            f"note: {' '.join(given)} sets the {what}, which {stage} does not read; the collected games' "
            f"{section} is set with {fix}.",
            file=sys.stderr,
        )


def check_options(stage: str, overrides: list[str]) -> None:
    """A dash option guidepipe does not take (Hydra's ``--info``, ``-cd``) was read as an override and
    explained as a value to quote."""
    unknown = [a for a in overrides if a.startswith("-") and a not in ("-h", "--help")]
    if unknown:
        raise ConfigError(
            f"unknown option {unknown[0]}: `guidepipe {stage}` takes key=value overrides, -m (--multirun), "
            "--help, and Hydra's printing flags --cfg job|hydra|all with --resolve and -p KEY; Hydra's other "
            "flags are not passed on (GUIDEPIPE_CONF points at another conf/ folder)."
        )


def _main(args: list[str]) -> None:
    if not args:
        print_help()
        sys.exit(2)  # no stage: a usage error, as argparse reports one
    if args[0] in ("-h", "--help", "help"):
        print_help()
        return
    if args[0] == "--version":
        from importlib.metadata import version

        print(f"guidepipe {version('guidepipe')}")
        return
    stage, rest = args[0], args[1:]
    if stage not in STAGES:
        from guidepipe.config_checks import nearest_key

        near = nearest_key(stage, list(STAGES))
        hint = f" (did you mean {near}?)" if near else ""
        print(f"error: unknown stage '{stage}'{hint}. Stages: {', '.join(STAGES)}. {USAGE}", file=sys.stderr)
        sys.exit(2)
    multirun = any(a in ("-m", "--multirun") for a in rest)
    printing, rest = split_hydra_flags(rest)
    overrides = expand_aliases([a for a in rest if a not in ("-m", "--multirun")])
    if "--version" in overrides:
        return _main(["--version"])
    try:
        check_options(stage, overrides)
        check_printing(stage, printing, multirun)
        _note_unread_sections(stage, overrides)
        if any(a in ("-h", "--help") for a in overrides):
            show_stage_help(stage, [a for a in overrides if a not in ("-h", "--help")])
            return
        compose(stage, overrides, multirun, ranges=not printing)  # --cfg shows any values, as --help
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(err.exit_code)
    _hydra_run(stage, overrides, multirun, tuple(printing))  # with --cfg Hydra prints and runs nothing


if __name__ == "__main__":
    main()
