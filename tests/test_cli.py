import os
import re
import subprocess
import sys

import pytest

from guidepipe.stages import STAGES


def guidepipe(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "guidepipe.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=120
    )


def test_help_lists_every_stage():
    result = guidepipe("--help")
    assert result.returncode == 0
    for stage in STAGES:
        assert f"  {stage} " in result.stdout


def test_python_dash_m_guidepipe_is_the_same_command():
    """`python -m guidepipe` said guidepipe has no __main__ (a venv without its scripts on PATH)."""
    result = subprocess.run([sys.executable, "-m", "guidepipe", "--help"], capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout == guidepipe("--help").stdout


def test_stage_help_shows_its_config():
    result = guidepipe("evaluate", "--help")
    assert result.returncode == 0
    assert "suites:" in result.stdout and "goal_radius: 37.5" in result.stdout
    # the group options it can pick, read from conf/ (a group with only `default` is no choice)
    assert "  human: epsilon_follow, hesitant, noisy, pulling" in result.stdout
    assert "  experiment: " in result.stdout and "recordings" in result.stdout.split("  experiment: ")[1]
    assert "  evaluate: default" not in result.stdout
    # the sections that pick a learned agent's checkpoint, which evaluate reads too
    assert (
        "\nmodel:" in result.stdout and "\ntrain:" in result.stdout and "  model: afbc, bc" in result.stdout
    )


def test_stage_help_shows_every_section_its_output_depends_on():
    from omegaconf import OmegaConf

    result = guidepipe("train", "--help")
    shown = OmegaConf.create(result.stdout.split("\nConfig groups")[0].split("\n", 2)[2])
    for section in (
        "collect",
        "collect_env",
        "collect_human",
        "repr",
        "preprocess",
        "model",
        "train",
        "seed",
    ):
        assert section in shown, section  # all of them feed the checkpoint's address
    assert "  env@collect_env: paper, recordings" in result.stdout  # how the collection env is picked
    assert "  human@collect_human: epsilon_follow, hesitant, noisy, pulling" in result.stdout


@pytest.mark.parametrize(
    ("override", "named"),
    [
        ("evaluate.gamez=3", "gamez"),
        ("env.goal_radiuss=1", "goal_radiuss"),
        ("evaluate.games=abc", "evaluate.games"),
    ],
)
def test_bad_overrides_exit_2_naming_the_key(override, named, tmp_path):
    result = guidepipe("evaluate", override, f"paths.root={tmp_path}")
    assert result.returncode == 2
    assert named in result.stderr
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1  # one paragraph
    assert not (tmp_path / "outputs").exists()  # refused before any work


@pytest.mark.parametrize(
    ("override", "quoted"),
    [
        ("collect.path=/data/games, take 2 (copy)", "\"collect.path='/data/games, take 2 (copy)'\""),
        ("collect.name=[a", "\"collect.name='[a'\""),
    ],
)
def test_a_value_hydra_cannot_read_gets_the_quoted_override(override, quoted, tmp_path):
    """Hydra reads commas and brackets in a value as syntax; "check the spelling of the key" sent
    users after a typo in a correct key."""
    result = guidepipe("collect", "collect=import", override, f"paths.root={tmp_path}")
    assert result.returncode == 2
    assert quoted in result.stderr and "spelling" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "data").exists()


def test_the_quoted_value_is_read_as_one_string(tmp_path):
    from guidepipe.cli import compose

    cfg = compose(
        "collect", ["collect=import", "collect.path='/data/games, take 2 (copy)'", f"paths.root={tmp_path}"]
    )
    assert cfg.collect.path == "/data/games, take 2 (copy)"


def test_bad_sweep_value_is_refused_before_the_sweep():
    result = guidepipe("train", "-m", "model.critic_width=128,abc")
    assert result.returncode == 2 and "model.critic_width" in result.stderr


def test_version_after_a_stage_prints_the_version():
    result = guidepipe("train", "--version")
    assert result.returncode == 0 and result.stdout.startswith("guidepipe ")


def test_compose_refuses_a_stage_that_does_not_exist():
    """It returned the config of stage 'trian', whose checks of the real stage never ran."""
    from guidepipe.cli import compose
    from guidepipe.errors import ConfigError

    with pytest.raises(ConfigError, match="unknown stage 'trian'"):
        compose("trian", [])


def test_no_stage_prints_the_usage_and_exits_2():
    result = guidepipe()
    assert result.returncode == 2 and "usage: guidepipe STAGE" in result.stdout


@pytest.mark.parametrize("flags", [["--cfg", "job"], ["-c", "job", "--resolve"], ["--cfg=job"]])
def test_hydras_cfg_flag_prints_the_composed_config_and_runs_nothing(flags, tmp_path):
    """``--cfg job`` was read as an override, refused with advice to quote it."""
    from omegaconf import OmegaConf

    result = guidepipe("train", *flags, "model=bc", "train.epochs=0", f"paths.root={tmp_path}")
    assert result.returncode == 0, result.stderr
    shown = OmegaConf.create(result.stdout)
    assert shown.model.name == "bc" and shown.train.epochs == 0 and shown.paths.root == str(tmp_path)
    assert not any(tmp_path.iterdir())  # nothing ran: no run dir, no store


@pytest.mark.parametrize(
    ("flags", "words"),
    [
        (["-p", "collect"], "-p only work with --cfg"),  # without --cfg the stage ran unchecked
        (["--resolve"], "--resolve only work with --cfg"),
        (["--cfg", "jobs"], "--cfg takes job, hydra or all"),
        (["-m", "--cfg", "job", "collect.games=1,2"], "drop -m"),  # a traceback from Hydra before
        # Hydra's traceback: --cfg hydra holds no paths.* for the run dir to be made of
        (["--cfg", "hydra", "--resolve"], "--cfg all --resolve -p hydra"),
        (["--cfg", "hydra", "-p", "hydra.run.dir"], "--cfg all -p hydra.run.dir"),
        (["--cfg", "all", "-p", "hydra.sweep.subdir"], "exists only in a sweep"),
        (
            ["--cfg", "job", "-p", "hydra.run.dir"],
            "--cfg all -p hydra.run.dir",
        ),  # Hydra's "not found", exit 1
        # explained as a value to quote, and the quoting it advised failed the same way
        (["--info"], "unknown option --info"),
        (["-cd", "conf2"], "unknown option -cd"),
    ],
)
def test_hydras_printing_flags_out_of_their_combinations_exit_2(flags, words, tmp_path):
    result = guidepipe("collect", *flags, f"paths.root={tmp_path}")
    assert result.returncode == 2 and words in result.stderr and "Traceback" not in result.stderr
    assert not any(tmp_path.iterdir())


def test_the_evaluation_human_and_env_given_to_collect_get_a_note_naming_theirs(tmp_path):
    result = guidepipe("collect", "--cfg", "job", "human=noisy", "env.width=600", f"paths.root={tmp_path}")
    assert result.returncode == 0
    assert "which collect does not read" in result.stderr and "human@collect_human=noisy" in result.stderr
    assert "the collected games' env is set with collect_env.width=600" in result.stderr


@pytest.mark.parametrize(
    ("override", "words"),
    [
        (
            "collect.name=x-${collect.sed}",
            "collect.name cannot be resolved: Interpolation key 'collect.sed' not found",
        ),
        ("collect.name=x-${oops:x}", "collect.name cannot be resolved: Unsupported interpolation type oops"),
        ("collect.name=x-${collect.name}", "collect.name cannot be resolved: Recursive interpolation"),
        ("experiment_name=${nope}", "experiment_name cannot be resolved"),
    ],
)
def test_a_reference_to_nothing_is_refused_at_compose(override, words):
    """It was a traceback from the range checks, or (experiment_name) from the tracker after the run
    dir was made."""
    from guidepipe.cli import compose
    from guidepipe.errors import ConfigError

    with pytest.raises(ConfigError, match=re.escape(words)):
        compose("collect", [override])
    with pytest.raises(ConfigError, match="cannot be resolved"):  # --cfg job --resolve composes so too
        compose("collect", [override], ranges=False)


def test_compose_leaves_a_callers_hydra_context_as_it_was():
    """A notebook inside its own initialize_config_dir lost it: compose cleared Hydra's global state."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from guidepipe.cli import compose, conf_dir

    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        compose("train", ["model=bc"])
        assert hydra_compose("config", overrides=["stage=train"]).model.name == "afbc"


def test_guidepipe_conf_may_be_relative_and_must_hold_a_config(tmp_path, monkeypatch):
    import shutil

    from guidepipe.cli import compose, conf_dir
    from guidepipe.errors import ConfigError

    shutil.copytree(conf_dir(), tmp_path / "myconf")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("GUIDEPIPE_CONF", "myconf")
    assert compose("collect", ["collect.games=3"]).collect.games == 3
    monkeypatch.setenv("GUIDEPIPE_CONF", "nowhere")
    with pytest.raises(
        ConfigError, match="GUIDEPIPE_CONF=nowhere names .*nowhere, which holds no config.yaml"
    ):
        compose("collect", [])


def test_config_group_mistakes_name_the_fix(tmp_path, monkeypatch):
    """Hydra's own advice was for a defaults list ('override experiment: smoke'), or named no fix."""
    import shutil

    from guidepipe.cli import compose, conf_dir
    from guidepipe.errors import ConfigError

    with pytest.raises(ConfigError, match="Drop the \\+: `guidepipe collect experiment=smoke`"):
        compose("collect", ["+experiment=smoke"])
    shutil.copytree(conf_dir(), tmp_path / "conf")
    (tmp_path / "conf" / "experiment" / "mine.yaml").write_text("collect:\n  games: 3\n")  # no package line
    monkeypatch.setenv("GUIDEPIPE_CONF", str(tmp_path / "conf"))
    with pytest.raises(ConfigError, match="needs `# @package _global_` as its first line"):
        compose("collect", ["experiment=mine"])


def test_a_misspelt_key_in_a_conf_file_names_the_file_and_the_nearest_key(tmp_path, monkeypatch):
    """The nearest key was looked for in a compose with the same file, which failed again: no hint, and
    the advice was for an override (+key=value)."""
    import shutil

    from guidepipe.cli import compose, conf_dir
    from guidepipe.errors import ConfigError

    shutil.copytree(conf_dir(), tmp_path / "conf")
    (tmp_path / "conf" / "experiment" / "typo.yaml").write_text("# @package _global_\ntrain:\n  epoch: 3\n")
    monkeypatch.setenv("GUIDEPIPE_CONF", str(tmp_path / "conf"))
    with pytest.raises(ConfigError) as err:
        compose("train", ["experiment=typo"])
    message = str(err.value)
    assert "(did you mean train.epochs?)" in message and "+key=value" not in message
    assert f"Fix the key in {tmp_path / 'conf' / 'experiment' / 'typo.yaml'}" in message


def test_a_failed_run_in_a_given_run_dir_leaves_the_users_folders(tmp_path):
    """Its two parents were removed when empty, as runs/<stage>/ and runs/ are, though the user made them."""
    (tmp_path / "mine" / "a").mkdir(parents=True)
    run_dir = tmp_path / "mine" / "a" / "run"
    result = guidepipe("train", "collect.name=nothing", f"hydra.run.dir={run_dir}", f"paths.root={tmp_path}",
                       "tracking=none")  # fmt: skip
    assert result.returncode == 1 and "does not exist" in result.stderr
    assert not run_dir.exists() and (tmp_path / "mine" / "a").is_dir()


def test_unknown_stage_exits_2():
    result = guidepipe("trian")
    assert result.returncode == 2 and "collect" in result.stderr


def test_stage_help_shows_out_of_range_values_instead_of_refusing_them():
    result = guidepipe("train", "train.epochs=0", "--help")
    assert result.returncode == 0 and "epochs: 0" in result.stdout


def test_the_recordings_readme_spelling_imports_like_collect_import():
    from guidepipe.cli import expand_aliases

    assert expand_aliases(["source=import", "import.path=../x", "collect.games=3"]) == [
        "collect=import",
        "collect.path=../x",
        "collect.games=3",
    ]
    result = guidepipe("collect", "source=import", "import.path=/no/such/folder", "--help")
    assert result.returncode == 0 and "source: import" in result.stdout and "/no/such/folder" in result.stdout


def test_a_failed_run_leaves_no_empty_run_dir(tmp_path):
    """train with no processed data fails in the stage, after Hydra made its run dir."""
    result = guidepipe("train", f"paths.root={tmp_path}", "tracking=none")
    assert result.returncode != 0 and "error:" in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "outputs" / "runs").exists()  # not even the empty folders above the run dir


def test_a_failed_run_under_debug_shows_the_traceback_and_leaves_no_empty_run_dir(tmp_path):
    result = guidepipe("train", f"paths.root={tmp_path}", "tracking=none", "debug=true")
    assert result.returncode != 0 and "Traceback" in result.stderr and "GuidepipeError" in result.stderr
    assert not (tmp_path / "outputs" / "runs").exists()


def test_help_into_a_closed_pipe_is_not_an_error():
    import subprocess
    import sys

    cmd = f"{sys.executable} -m guidepipe.cli all --help | head -1"
    result = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout.startswith("guidepipe all:")
    assert "BrokenPipeError" not in result.stderr and "Traceback" not in result.stderr


def test_version_is_printed():
    result = guidepipe("--version")
    assert result.returncode == 0 and result.stdout.startswith("guidepipe ")


def test_all_says_that_it_trains_pipeline_models_whatever_model_is_chosen(monkeypatch, capsys):
    from guidepipe.data import keys
    from guidepipe.stages import all_stages

    monkeypatch.setattr(keys, "hydra_overrides", lambda: ["stage=all", "model=bc", "train.epochs=2"])
    all_stages._note_model_choice()
    assert "note: all trains every model of pipeline.models; model=bc" in capsys.readouterr().out
    monkeypatch.setattr(keys, "hydra_overrides", lambda: ["stage=all", "model.hidden=[64]"])
    all_stages._note_model_choice()
    assert capsys.readouterr().out == ""


def test_all_says_that_it_plays_pipeline_agents_whatever_agent_is_chosen(monkeypatch, capsys):
    """`all agent=baseline` evaluated every agent anyway, the learned ones by argmax, without a word."""
    from guidepipe.data import keys
    from guidepipe.stages import all_stages

    for chosen in ("agent=baseline", "agent.agents=[baseline,bc]"):
        monkeypatch.setattr(keys, "hydra_overrides", lambda c=chosen: ["stage=all", c])
        all_stages._note_agent_choice()
        note = "note: all evaluates pipeline.evaluate_agents and pipeline.models, not agent.agents"
        assert f"{note}; {chosen}" in capsys.readouterr().out
    monkeypatch.setattr(keys, "hydra_overrides", lambda: ["stage=all", "agent.temperature=1.0"])
    all_stages._note_agent_choice()
    assert capsys.readouterr().out == ""


def test_runs_started_together_get_their_own_run_dirs(tmp_path):
    """Two runs in the same second once shared a run dir, and one copied the other's checkpoint."""
    args = ["evaluate", "agent=baseline", "evaluate.suites=[0]", "evaluate.games=2", "evaluate.gifs=0"]
    cmd = [sys.executable, "-m", "guidepipe.cli", *args, f"paths.root={tmp_path}", "tracking=none"]
    runs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in range(2)]
    assert all(run.wait(timeout=120) == 0 for run in runs)
    dirs = sorted(p.name for p in (tmp_path / "outputs" / "runs" / "evaluate").iterdir())
    assert len(dirs) == 2 and {d.rsplit("-", 1)[1] for d in dirs} == {str(run.pid) for run in runs}


@pytest.mark.parametrize(
    ("stage", "overrides", "named"),
    [
        ("evaluate", ["agent=baseline", "env.width=10", "env.height=10"], "env.width"),
        ("collect", ["collect.games=2", "collect_env.goal_radius=1000"], "collect_env.goal_radius"),
    ],
)
def test_env_settings_that_admit_no_map_fail_with_the_keys_to_change(stage, overrides, named, tmp_path):
    """Map sampling looped forever on these (no error, no exit): now one paragraph, exit 1."""
    result = guidepipe(stage, *overrides, f"paths.root={tmp_path}", "tracking=none")
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert "no solvable map" in result.stderr and named in result.stderr
    assert not (tmp_path / "outputs" / "runs").exists() and not (tmp_path / "data").exists()


def test_sigterm_stops_a_stage_like_ctrl_c(tmp_path):
    """SIGTERM's default killed at once: no note, and the run dir (and any tmp dir) stayed behind."""
    import signal
    import time

    args = ["collect", "collect.games=5000", f"paths.root={tmp_path}", "tracking=none"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "guidepipe.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    runs = tmp_path / "outputs" / "runs" / "collect"
    deadline = time.monotonic() + 60
    while not (runs.is_dir() and any(runs.iterdir())) and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(1.0)  # into the stage: the games are being played
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143 and "terminated (SIGTERM)" in err and "Traceback" not in err
    assert not (tmp_path / "outputs" / "runs").exists() and not (tmp_path / "data").exists()


def test_an_absolute_outputs_folder_holds_the_run_dirs(tmp_path):
    """paths.outputs=/abs once gave the run dir ./abs/runs (the root and the folder were joined with a
    "/"), so the run's files landed under the working directory while its checkpoints went to /abs."""
    out = tmp_path / "elsewhere"
    args = ["evaluate", "agent=baseline", "evaluate.suites=[0]", "evaluate.games=2", "evaluate.gifs=0"]
    result = guidepipe(*args, f"paths.root={tmp_path / 'root'}", f"paths.outputs={out}", "tracking=none")
    assert result.returncode == 0, result.stderr
    assert len(list((out / "runs" / "evaluate").iterdir())) == 1
    assert not (tmp_path / "root" / out.relative_to("/")).exists()


@pytest.mark.parametrize(
    ("args", "hint"),
    [
        (["train", "epoch=3"], "did you mean train.epochs?"),  # a section's key given at the top level
        (["train", "+games=3"], "did you mean collect.games or evaluate.games?"),
        (["train", "collect=import", "collect.pathh=x"], "did you mean collect.path?"),
        (["trian"], "did you mean train?"),
        (["report", "hydra.rundir=x"], "did you mean hydra.run.dir?"),  # Hydra's keys among Hydra's keys
    ],
)
def test_misspellings_get_the_nearest_real_name(args, hint):
    result = guidepipe(*args)
    assert result.returncode == 2 and hint in result.stderr, result.stderr


def _submitit_installed() -> bool:
    from guidepipe.config_messages import LAUNCHER_PLUGINS, _installed

    return _installed(LAUNCHER_PLUGINS["submitit_"][0])


@pytest.mark.skipif(_submitit_installed(), reason="the submitit launcher is installed here")
@pytest.mark.parametrize("launcher", ["slurm", "submitit_slurm"])
def test_a_launcher_whose_plugin_is_missing_says_what_to_install(launcher, tmp_path):
    """hydra/launcher=slurm without hydra-submitit-launcher said "check the spelling" of a correct key."""
    result = guidepipe("train", "-m", f"hydra/launcher={launcher}", f"paths.root={tmp_path}")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "pip install -e '.[slurm]'" in result.stderr and "spelling" not in result.stderr
    assert not (tmp_path / "outputs").exists()


def _interrupt(*args, **kwargs):
    raise KeyboardInterrupt  # Ctrl-C


def _interrupt_a_clean_up(*args, **kwargs):
    """Ctrl-C in OmegaConf's making of a node, whose clean-up then fails on the half-made node."""
    try:
        _interrupt()
    finally:
        None._invalidate_flags_cache()


@pytest.mark.parametrize("where", ["compose", "omegaconf", "hydra"])
def test_ctrl_c_while_the_config_is_composed_gives_the_note_not_a_traceback(
    where, monkeypatch, capsys, tmp_path
):
    """In the first ~1.5 s (guidepipe's checks, then Hydra's own compose) Ctrl-C printed a traceback."""
    import hydra

    from guidepipe import cli

    if where == "hydra":
        monkeypatch.setattr(hydra, "main", lambda **kwargs: lambda task: _interrupt)
    else:
        monkeypatch.setattr(cli, "compose", _interrupt if where == "compose" else _interrupt_a_clean_up)
    args = ["collect", f"paths.root={tmp_path}", "tracking=none"]
    with pytest.raises(SystemExit) as stopped:
        cli.main(args)
    err = capsys.readouterr().err
    assert stopped.value.code == 130 and err.strip().startswith("guidepipe collect: interrupted.")
    assert len(err.strip().splitlines()) == 1
    with pytest.raises(
        KeyboardInterrupt if where != "omegaconf" else AttributeError
    ):  # debug=true: the traceback
        cli.main([*args, "debug=true"])


# Runs `python -m guidepipe ARGS` with a real SIGINT sent to itself when MODULE is first imported.
SIGINT_ON_IMPORT = """
import os, runpy, signal, sys

MODULE = sys.argv[1]
# As at a terminal: a job started in the background by a non-interactive shell (CI, nohup ... &)
# inherits SIGINT ignored, and Python then keeps it ignored.
signal.signal(signal.SIGINT, signal.default_int_handler)

class SigintOnImport:
    def find_spec(self, name, path=None, target=None):
        if name == MODULE:
            sys.meta_path.remove(self)
            os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C lands while the module is being imported
        return None

sys.meta_path.insert(0, SigintOnImport())
sys.argv = ["guidepipe", *sys.argv[2:]]
runpy.run_module("guidepipe", run_name="__main__", alter_sys=True)
"""


@pytest.mark.parametrize("module", ["numpy", "hydra"])
def test_ctrl_c_in_the_start_up_imports_gives_the_note_not_a_traceback(module, tmp_path):
    """`import guidepipe` imported gymnasium (and numpy), 0.2 s before the CLI's Ctrl-C handling was in
    force: a Ctrl-C then showed a traceback and ended by SIGINT."""
    args = ["collect", "collect.games=2", "collect.max_steps=20", f"paths.root={tmp_path}", "tracking=none"]
    result = subprocess.run(
        [sys.executable, "-c", SIGINT_ON_IMPORT, module, *args], capture_output=True, text=True, timeout=60
    )
    assert "Traceback" not in result.stderr, result.stderr
    assert result.returncode == 130 and result.stderr.strip().startswith("guidepipe collect: interrupted.")
    assert not (tmp_path / "data").exists()


def _unhandled_interrupt_mark_found() -> bool:
    import ctypes

    try:
        ctypes.c_int.in_dll(ctypes.pythonapi, "_Py_UnhandledKeyboardInterrupt")
    except (AttributeError, ValueError, OSError):
        return False
    return True


@pytest.mark.skipif(
    not _unhandled_interrupt_mark_found(),
    reason="this CPython keeps its unhandled-interrupt mark where guidepipe cannot clear it (README)",
)
def test_a_caught_ctrl_c_ends_python_dash_m_with_its_status_not_sigint(tmp_path):
    """A Ctrl-C that left an exec of a string (a dataclass being made) made `python -m guidepipe` end
    by SIGINT (status -2) after the note and sys.exit(130)."""
    (tmp_path / "interrupted.py").write_text(
        "from guidepipe import cli\n"
        "try:\n"
        "    exec('raise KeyboardInterrupt')\n"
        "except KeyboardInterrupt as err:\n"
        "    cli.exit_stopped('collect', err)\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path])}
    result = subprocess.run(
        [sys.executable, "-m", "interrupted"], capture_output=True, text=True, env=env, timeout=60
    )
    assert result.returncode == 130 and "guidepipe collect: interrupted." in result.stderr


def test_nothing_is_logged_after_a_stage_ends_by_torch_at_exit(tmp_path):
    """A Ctrl-C during torch's start-up cut its logging set-up short, and the job's INFO logging then
    printed torch's FakeTensor cache statistics (3 lines, at exit) after the interrupt note."""
    script = (
        "import logging, sys\n"
        "import torch\n"
        "logging.getLogger('torch').setLevel(logging.NOTSET)  # as if torch's logging set-up was cut short\n"
        "from guidepipe.cli import main\n"
        "main(sys.argv[1:])\n"
    )
    args = ["collect", "collect.games=2", "collect.max_steps=20", f"paths.root={tmp_path}", "tracking=none"]
    result = subprocess.run(
        [sys.executable, "-c", script, *args], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert "FakeTensor" not in result.stdout + result.stderr
