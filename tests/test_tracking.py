"""Tracking against a real MLflow store in tmp_path: params, metrics, artifacts, multirun parent/child."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest
from omegaconf import OmegaConf

from guidepipe.errors import GuidepipeError
from guidepipe.tracking import (
    MlflowTracker,
    NullTracker,
    end_open_sweeps,
    end_sweep,
    flatten,
    make_tracker,
    resolve_uri,
)

REPO = Path(__file__).resolve().parents[1]


def _client(uri: str):
    import mlflow

    return mlflow.MlflowClient(tracking_uri=uri)


def test_flatten_nested_config():
    flat = flatten({"model": {"name": "afbc", "hidden": [512, 256]}, "seed": 0})
    assert flat == {"model.name": "afbc", "model.hidden": "[512, 256]", "seed": "0"}


def test_relative_sqlite_uri_is_under_root(tmp_path):
    uri = resolve_uri("sqlite:///outputs/mlflow.db", tmp_path)
    assert uri == f"sqlite:///{tmp_path.resolve()}/outputs/mlflow.db"
    assert (tmp_path / "outputs").is_dir()
    assert resolve_uri("http://127.0.0.1:5000", tmp_path) == "http://127.0.0.1:5000"


def test_make_tracker_respects_enabled(tmp_path):
    off = OmegaConf.create({"tracking": {"enabled": False, "uri": "x", "experiment": "e"}, "paths": {}})
    assert isinstance(make_tracker(off), NullTracker)
    with NullTracker().run("x", tags={}):
        NullTracker().log_metrics({"a": 1.0})


def test_every_run_is_tagged_with_the_experiment_name(store):
    from guidepipe.cli import compose

    cfg = compose("train", ["experiment=paper_table1", f"paths.root={store}"])
    tracker = make_tracker(cfg)
    with tracker.run("train-tagged", tags={"stage": "train"}) as run:
        pass
    tags = _client(tracker.uri).get_run(run.info.run_id).data.tags
    assert tags["experiment"] == "paper_table1" and tags["stage"] == "train"


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    """One sqlite store for the module: creating its tables takes seconds."""
    return tmp_path_factory.mktemp("store")


def test_run_logs_params_metrics_artifacts(store, tmp_path):
    tracker = MlflowTracker("sqlite:///outputs/mlflow.db", "test", root=store)
    note = tmp_path / "note.txt"
    note.write_text("hello")
    params = {f"p{i}": i for i in range(150)}  # more than one MLflow batch
    with tracker.run("train-test", tags={"stage": "train", "repr": "lidar"}) as run:
        tracker.log_params(params)
        for step in range(3):
            tracker.log_metrics({"val_acc": 0.5 + step / 10}, step=step)
        tracker.log_artifact(note, artifact_path="extra")
        tracker.log_table(pd.DataFrame({"a": [1, 2]}), "table.json")
        tracker.set_tags({"dataset_hash": "abc"})
    client = _client(tracker.uri)
    got = client.get_run(run.info.run_id)
    assert got.data.params["p149"] == "149"
    assert got.data.tags["stage"] == "train" and got.data.tags["dataset_hash"] == "abc"
    assert got.data.tags["git_commit"] not in ("", "unknown")  # the code's commit, wherever paths.root is
    history = client.get_metric_history(run.info.run_id, "val_acc")
    assert [m.step for m in history] == [0, 1, 2]
    assert history[-1].value == pytest.approx(0.7)
    files = {a.path for a in client.list_artifacts(run.info.run_id)}
    assert {"extra", "table.json"} <= files
    assert (store / "outputs" / "mlartifacts").is_dir()  # artifacts beside the db, not in the cwd


def test_nested_run_has_parent(store):
    tracker = MlflowTracker("sqlite:///outputs/mlflow.db", "nested", root=store)
    with tracker.run("outer", tags={}) as outer, tracker.run("inner", tags={}, nested=True) as inner:
        pass
    got = _client(tracker.uri).get_run(inner.info.run_id)
    assert got.data.tags["mlflow.parentRunId"] == outer.info.run_id


TASK = """
import sys
import hydra
from guidepipe.config import register_configs
from guidepipe.tracking import make_tracker

def task(cfg):
    tracker = make_tracker(cfg)
    with tracker.run(f"job-{cfg.model.critic_width}", tags={"stage": cfg.stage}):
        tracker.log_metrics({"width": cfg.model.critic_width})

register_configs()
hydra.main(config_path=sys.argv.pop(1), config_name="config", version_base="1.3")(task)()
"""


@pytest.mark.slow  # a Hydra multirun in a subprocess: about 15-20 s on this machine
@pytest.mark.parametrize("launcher", ["basic", "local"])  # local: joblib, jobs in other processes
def test_multirun_gives_one_parent_with_a_child_per_job(tmp_path, launcher):
    """The sweep dir carries the launching process's pid (two sweeps started in the same second get
    their own); jobs in joblib's worker processes must still find the parent run written there."""
    script = tmp_path / "task.py"
    script.write_text(textwrap.dedent(TASK))
    args = [
        sys.executable, str(script), str(REPO / "conf"), "--multirun", "stage=train",
        "model.critic_width=128,256", f"paths.root={tmp_path}", f"paths.outputs={tmp_path}/outputs",
        "tracking.experiment=sweep", "hydra/hydra_logging=disabled", "hydra/job_logging=disabled",
        f"hydra/launcher={launcher}",
    ]  # fmt: skip
    done = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    uri = resolve_uri("sqlite:///outputs/mlflow.db", tmp_path)
    client = _client(uri)
    runs = client.search_runs([client.get_experiment_by_name("sweep").experiment_id])
    parents = [r for r in runs if "mlflow.parentRunId" not in r.data.tags]
    children = [r for r in runs if "mlflow.parentRunId" in r.data.tags]
    assert len(parents) == 1 and len(children) == 2
    assert {r.data.tags["mlflow.parentRunId"] for r in children} == {parents[0].info.run_id}
    assert sorted(r.data.metrics["width"] for r in children) == [128, 256]
    assert parents[0].info.status == "FINISHED"
    assert "model.critic_width=128,256" in parents[0].data.tags["sweep"].split()
    assert parents[0].data.tags["launcher"] == launcher
    # the sweep's config on the parent too (DESIGN.md 8): the swept key as swept, the rest as the jobs'
    params = parents[0].data.params
    assert params["model.critic_width"] == "128,256" and params["stage"] == "train"
    assert "train.lr" in params and "hydra.run.dir" not in params
    (artifact,) = client.list_artifacts(parents[0].info.run_id)
    assert artifact.path == "config.yaml"
    (parent_file,) = tmp_path.rglob("multirun/train/*/mlflow_parent.json")  # one sweep dir for all jobs
    assert parent_file.parent.name.rsplit("-", 1)[1].isdigit()


def _hydra_launcher(choice: str):
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from guidepipe.config import register_configs

    register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
            cfg = compose("config", ["stage=train", f"hydra/launcher={choice}"], return_hydra_config=True)
    finally:
        GlobalHydra.instance().clear()
    return cfg.hydra.launcher


def test_local_launcher_config_is_joblib_with_two_jobs():
    launcher = _hydra_launcher("local")
    assert launcher._target_.endswith("JoblibLauncher") and launcher.n_jobs == 2


def test_slurm_launcher_config_extends_submitit():
    pytest.importorskip(
        "hydra_plugins.hydra_submitit_launcher", reason="optional extra: pip install '.[slurm]'"
    )
    launcher = _hydra_launcher("slurm")
    assert launcher._target_.endswith("SlurmLauncher") and launcher.cpus_per_task == 2


def test_evaluate_and_report_runs_say_what_they_played_and_came_from(tmp_path):
    """An evaluate run used to carry five params (two evaluations at other temperatures looked alike),
    its metrics no interval of a paired difference, and folders were logged inside their own name
    (gifs/gifs/...); a baseline-only evaluation over training seeds gave the report an empty table."""
    from guidepipe.cli import compose
    from guidepipe.stages import evaluate, report

    overrides = ["agent.agents=[baseline,oracle]", "evaluate.suites=[0]", "evaluate.games=6", "evaluate.gifs=1",
                 "evaluate.train_seeds=[0,1]", "agent.temperature=0.7", f"paths.root={tmp_path}"]  # fmt: skip
    cfg = compose("evaluate", overrides)
    tracker = make_tracker(cfg)
    evaluate.run(cfg, tracker, out_dir=tmp_path / "eval")
    report.run(compose("report", [f"paths.root={tmp_path}"]), tracker)
    client = _client(tracker.uri)
    runs = {
        r.data.tags["stage"]: r
        for r in client.search_runs([client.get_experiment_by_name(cfg.tracking.experiment).experiment_id])
    }
    played = runs["evaluate"].data
    assert played.params["agent.temperature"] == "0.7" and played.params["env.goal_radius"] == str(
        cfg.env.goal_radius
    )
    assert played.params["train_seeds"] == "-"  # no learned agent played, so no training seed did
    for key in ("diff_vs_baseline", "diff_ci_low", "diff_ci_high", "timeout_rate", "stall_rate", "games"):
        assert f"oracle.0-obs.{key}" in played.metrics, key
    gifs = {a.path for a in client.list_artifacts(runs["evaluate"].info.run_id, "gifs")}
    assert gifs and all(p.startswith("gifs/") and p.endswith(".gif") for p in gifs)
    reported = client.list_artifacts(runs["report"].info.run_id, "report")
    assert "report/report.md" in {a.path for a in reported}
    for stage in ("evaluate", "report"):  # DESIGN.md section 8: every run has its resolved config
        run_id = runs[stage].info.run_id
        assert "config.yaml" in {a.path for a in client.list_artifacts(run_id)}, stage
        logged = OmegaConf.load(client.download_artifacts(run_id, "config.yaml", str(tmp_path / stage)))
        assert logged.paths.root == str(tmp_path) and runs[stage].data.params["paths.root"] == str(tmp_path)
    assert runs["report"].data.tags["results"] == str((tmp_path / "eval" / "results.json").resolve())
    md = (tmp_path / "outputs" / "report" / "report.md").read_text()
    assert "over training seeds" not in md and "Newcombe" in md


def test_a_new_sqlite_store_is_made_whole_before_it_is_used(tmp_path):
    """An interrupted first run left a half-made database that failed every later run: the store is
    built under a temporary name and linked into place, and a second tracker reuses it."""
    first = MlflowTracker("sqlite:///outputs/mlflow.db", "one", root=tmp_path)
    second = MlflowTracker("sqlite:///outputs/mlflow.db", "two", root=tmp_path)
    assert sorted(p.name for p in (tmp_path / "outputs").iterdir()) == ["mlflow.db"]  # no temporary left
    with first.run("a", tags={}), second.run("b", tags={}):
        pass
    assert {e.name for e in _client(first.uri).search_experiments()} >= {"one", "two"}


@pytest.mark.parametrize(
    "uri, words",
    [
        ("sqlite:///outputs/mlflow.db", "is not a database or was left half-made"),
        ("foo://bar", "Check tracking.uri"),
        (
            "http://127.0.0.1:9",
            "Check tracking.uri",
        ),  # nothing listens: refused at once, not retried for minutes
    ],
)
def test_a_store_that_cannot_be_used_is_one_paragraph_naming_the_fix(tmp_path, uri, words):
    (tmp_path / "outputs").mkdir()
    (tmp_path / "outputs" / "mlflow.db").write_text("not a database\n")
    with pytest.raises(GuidepipeError, match=words) as caught:
        MlflowTracker(uri, "broken", root=tmp_path)
    assert "tracking=none" in str(caught.value) and "\n" not in str(caught.value)


def test_a_sweep_that_stops_early_ends_its_parent_run(tmp_path):
    """Only Hydra's on_multirun_end closed the parent: a failed or interrupted sweep left it RUNNING."""
    from guidepipe import tracking

    tracker = MlflowTracker("sqlite:///outputs/mlflow.db", "early", root=tmp_path)
    client = _client(tracker.uri)
    for status in ("FAILED", "KILLED"):
        run = client.create_run(tracker.experiment_id, run_name=f"sweep-{status}")
        tracking._open_sweeps.append({"run_id": run.info.run_id, "uri": tracker.uri})
        end_open_sweeps(status)
        assert client.get_run(run.info.run_id).info.status == status and not tracking._open_sweeps


def test_an_interrupted_run_ends_killed_not_failed(tmp_path):
    """MLflow's own exit marks any exception FAILED; Ctrl-C (and SIGTERM, raised as an interrupt) is a
    stopped run, not a broken one."""
    tracker = MlflowTracker("sqlite:///outputs/mlflow.db", "stopped", root=tmp_path)
    with pytest.raises(KeyboardInterrupt), tracker.run("stopped", tags={}) as run:
        raise KeyboardInterrupt
    with pytest.raises(ValueError), tracker.run("broken", tags={}) as broken:
        raise ValueError("a bug")
    client = _client(tracker.uri)
    assert client.get_run(run.info.run_id).info.status == "KILLED"
    assert client.get_run(broken.info.run_id).info.status == "FAILED"


@pytest.mark.parametrize("local", [True, False])
def test_a_stopped_local_sweep_ends_its_open_job_runs_killed(tmp_path, local):
    """joblib kills its workers outright, so a job's run stayed RUNNING; a cluster's jobs may still run."""
    tracker = MlflowTracker("sqlite:///outputs/mlflow.db", "sweep", root=tmp_path)
    client = _client(tracker.uri)
    parent = client.create_run(tracker.experiment_id, run_name="collect-sweep")
    tags = {"mlflow.parentRunId": parent.info.run_id}
    open_job = client.create_run(tracker.experiment_id, run_name="job-0", tags=tags)
    done_job = client.create_run(tracker.experiment_id, run_name="job-1", tags=tags)
    client.set_terminated(done_job.info.run_id, status="FINISHED")
    other = client.create_run(tracker.experiment_id, run_name="not-of-this-sweep")
    end_sweep({"run_id": parent.info.run_id, "uri": tracker.uri, "local": local}, "KILLED")
    status = {r: client.get_run(r.info.run_id).info.status for r in (parent, open_job, done_job, other)}
    assert status[parent] == "KILLED" and status[done_job] == "FINISHED" and status[other] == "RUNNING"
    assert status[open_job] == ("KILLED" if local else "RUNNING")


@pytest.mark.slow  # two guidepipe processes: about 15 s
def test_a_failed_job_of_a_cli_sweep_marks_its_parent_failed(tmp_path):
    """The second job reuses the first's collect.name with other settings, which collect refuses."""
    args = [sys.executable, "-m", "guidepipe.cli", "collect", "-m", "experiment=smoke", "collect.games=2,3",
            "collect.name=same", f"paths.root={tmp_path}", "tracking.experiment=failing"]  # fmt: skip
    done = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 1 and "collect.games: 2 -> 3" in done.stderr, done.stderr[-2000:]
    client = _client(resolve_uri("sqlite:///outputs/mlflow.db", tmp_path))
    runs = client.search_runs([client.get_experiment_by_name("failing").experiment_id])
    (parent,) = [r for r in runs if r.info.run_name == "collect-sweep"]
    assert parent.info.status == "FAILED"
    assert "config.yaml" in {
        a.path
        for r in runs
        if r.info.run_name == "collect-same"
        for a in client.list_artifacts(r.info.run_id)
    }


def test_a_sqlite_uri_with_a_query_keeps_working(tmp_path):
    """``?timeout=30`` was taken as part of the file name: the store was made again on every run and failed."""
    uri = f"sqlite:///{tmp_path}/x.db?timeout=30"
    for name in ("one", "two"):
        with MlflowTracker(uri, name).run("a", tags={}):
            pass
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.db"]


@pytest.mark.slow  # a two-job joblib sweep, interrupted once both jobs' runs are open: about 20 s
@pytest.mark.parametrize(
    ("how", "code", "said"), [("ctrl-c", 130, "interrupted"), ("kill", 143, "terminated")]
)
def test_a_stopped_joblib_sweep_ends_every_run_killed_without_a_traceback(tmp_path, how, code, said):
    """Ctrl-C (SIGINT to the terminal's process group) printed joblib's traceback, and the jobs' runs,
    whose workers joblib kills outright, stayed RUNNING; `kill` of the sweep's process (SIGTERM to it
    alone) killed it at once, leaving every run RUNNING."""
    import contextlib
    import os
    import signal
    import time

    def own_group_with_default_sigint():  # a shell started in the background ignores SIGINT
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.setsid()

    args = [sys.executable, "-m", "guidepipe.cli", "collect", "-m", "hydra/launcher=local", "collect.games=5000",
            "collect.seed=1,2", "collect.name=s${collect.seed}", f"paths.root={tmp_path}"]  # fmt: skip
    proc = subprocess.Popen(
        args, cwd=tmp_path, preexec_fn=own_group_with_default_sigint, stderr=subprocess.PIPE, text=True
    )
    uri = resolve_uri("sqlite:///outputs/mlflow.db", tmp_path)
    deadline, running = time.monotonic() + 120, 0
    try:
        while running < 3 and time.monotonic() < deadline and proc.poll() is None:  # the parent and 2 jobs
            time.sleep(0.5)
            if list(tmp_path.glob("outputs/multirun/*/*/mlflow_parent.json")):  # the store is made
                found = _client(uri).search_runs(["0", "1"], filter_string="attributes.status = 'RUNNING'")
                running = len(found)
        assert running == 3, "the sweep's runs did not all start"
        if how == "ctrl-c":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == code and "Traceback" not in err and f"collect -m: {said}" in err, err[-3000:]
    runs = _client(uri).search_runs(["0", "1"])
    assert len(runs) == 3 and {r.info.status for r in runs} == {"KILLED"}
    assert not list((tmp_path / "data").glob("raw/*"))  # nothing half-written (a tmp dir is hidden)


DEAD_PID = str(2**22 + 12345)  # above Linux's largest pid_max: no such process


def test_runs_of_killed_processes_on_this_host_end_killed_when_a_tracker_opens(store):
    """A SIGKILLed stage cannot end its run, which stayed RUNNING for good with no end time."""
    import os
    import socket

    tracker = MlflowTracker("sqlite:///outputs/mlflow.db", "killed", root=store)
    with tracker.run("tagged", tags={}) as finished:
        pass
    tags = _client(tracker.uri).get_run(finished.info.run_id).data.tags
    assert tags["host"] == socket.gethostname() and tags["pid"] == str(os.getpid())
    client = _client(tracker.uri)
    here = socket.gethostname()
    made = {
        "dead": {"host": here, "pid": DEAD_PID},
        "alive": {"host": here, "pid": str(os.getpid())},
        "elsewhere": {"host": f"not-{here}", "pid": DEAD_PID},
        "untagged": {},
    }
    ids = {
        name: client.create_run(tracker.experiment_id, run_name=name, tags=t).info.run_id
        for name, t in made.items()
    }
    MlflowTracker("sqlite:///outputs/mlflow.db", "another-experiment", root=store)
    runs = {name: client.get_run(run_id).info for name, run_id in ids.items()}
    assert runs["dead"].status == "KILLED" and runs["dead"].end_time is not None
    assert {runs[n].status for n in ("alive", "elsewhere", "untagged")} == {"RUNNING"}


def test_a_sigkilled_stage_run_is_ended_by_the_next_tracker(store):
    import signal

    script = textwrap.dedent(
        f"""
        import time
        from guidepipe.tracking import MlflowTracker
        tracker = MlflowTracker("sqlite:///outputs/mlflow.db", "sigkill", root={str(store)!r})
        with tracker.run("killed", tags={{}}) as run:
            print(run.info.run_id, flush=True)
            time.sleep(60)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, cwd=REPO)
    try:
        run_id = proc.stdout.readline().strip()
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    tracker = MlflowTracker("sqlite:///outputs/mlflow.db", "sigkill", root=store)
    assert _client(tracker.uri).get_run(run_id).info.status == "KILLED"


def test_a_killed_first_runs_temporary_store_is_removed(store):
    """`.mlflow.db.tmp-<pid>-<hex>` of a run killed while it made the store stayed for good."""
    outputs = store / "outputs"
    outputs.mkdir(exist_ok=True)
    dead = [
        outputs / f".mlflow.db.tmp-{DEAD_PID}-0a1b2c3d",
        outputs / f".mlflow.db.tmp-{DEAD_PID}-0a1b2c3d-journal",
    ]
    live = outputs / ".mlflow.db.tmp-1-0a1b2c3d"  # pid 1 runs
    for path in [*dead, live]:
        path.write_bytes(b"half a database")
    MlflowTracker("sqlite:///outputs/mlflow.db", "temporaries", root=store)
    assert not any(p.exists() for p in dead) and live.exists()


def test_a_sweep_over_an_added_key_logs_it_under_the_configs_name(tmp_path):
    """`+agent.checkpoints.mine=a.pt,b.pt` was logged as a param named with the +, which MLflow
    refuses: the whole batch, and config.yaml after it, were not logged."""
    from hydra import compose, initialize_config_dir
    from omegaconf import open_dict

    from guidepipe.config import register_configs
    from guidepipe.tracking import MlflowTracker, _log_sweep_config

    register_configs()
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=["stage=evaluate"], return_hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.overrides.task = ["stage=evaluate", "+agent.checkpoints.mine=a.pt,b.pt", "seed=1,2"]
    tracker = MlflowTracker("sqlite:///outputs/mlflow.db", "sweep", root=tmp_path)
    client = tracker.mlflow.MlflowClient()
    run = client.create_run(tracker.experiment_id, run_name="evaluate-sweep")
    _log_sweep_config(client, run.info.run_id, cfg)
    params = client.get_run(run.info.run_id).data.params
    assert params["agent.checkpoints.mine"] == "a.pt,b.pt" and params["seed"] == "1,2"
    assert [a.path for a in client.list_artifacts(run.info.run_id)] == ["config.yaml"]
