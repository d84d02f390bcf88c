"""Experiment tracking behind a small protocol: MlflowTracker (default) and NullTracker (tests).

This is the only module that imports mlflow, and it does so lazily so ``guidepipe --help`` stays
fast. Stages receive a Tracker and never see mlflow:

    with tracker.run("train-afbc", tags={"stage": "train"}):
        tracker.log_params(flatten(cfg))
        tracker.log_metrics({"val_acc": 0.8}, step=3)

The default store is ``sqlite:///outputs/mlflow.db`` relative to ``paths.root``; ``tracking.uri=http://...``
points at a server. In a Hydra multirun, ``MultirunParent`` (registered in conf/config.yaml under
``hydra.callbacks``) opens one parent run and writes its id to ``<sweep dir>/mlflow_parent.json``; each job's
run becomes a child of it, also with the joblib or submitit launchers whose jobs run in other processes.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import re
import socket
import subprocess
import uuid
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, Protocol

from hydra.experimental.callback import Callback

from guidepipe.errors import GuidepipeError
from guidepipe.files import process_alive, remove_dead_temporaries, writer_tag

PARENT_FILE = "mlflow_parent.json"
HOST_TAG, PID_TAG = "host", "pid"  # where a run's process runs (end_dead_runs)
LOCAL_LAUNCHERS = ("basic", "joblib", "local")  # hydra/launcher choices whose jobs run on this machine


class Tracker(Protocol):
    def run(self, name: str, tags: dict, nested: bool = False) -> contextlib.AbstractContextManager: ...
    def log_params(self, params: dict) -> None: ...
    def log_config(self, config: dict) -> None: ...
    def log_metrics(self, metrics: dict, step: int | None = None) -> None: ...
    def log_artifact(self, path: str | Path, artifact_path: str | None = None) -> None: ...
    def log_table(self, table: Any, artifact_file: str) -> None: ...
    def set_tags(self, tags: dict) -> None: ...


class NullTracker:
    """Tracks nothing; for tests and ``tracking=none``."""

    @contextlib.contextmanager
    def run(self, name: str, tags: dict, nested: bool = False) -> Iterator[None]:
        yield None

    def log_params(self, params: dict) -> None:
        pass

    def log_config(self, config: dict) -> None:
        pass

    def log_metrics(self, metrics: dict, step: int | None = None) -> None:
        pass

    def log_artifact(self, path: str | Path, artifact_path: str | None = None) -> None:
        pass

    def log_table(self, table: Any, artifact_file: str) -> None:
        pass

    def set_tags(self, tags: dict) -> None:
        pass


def resolve_uri(uri: str, root: str | Path = ".") -> str:
    """A relative ``sqlite:///x.db`` becomes absolute under ``root`` (its folder is created)."""
    prefix = "sqlite:///"
    if not uri.startswith(prefix) or uri.startswith(prefix + "/"):
        return uri
    db = (Path(root) / uri[len(prefix) :]).resolve()
    db.parent.mkdir(parents=True, exist_ok=True)
    return prefix + str(db)


def flatten(params: Mapping, prefix: str = "") -> dict[str, str]:
    """Nested config -> {"model.critic_width": "256", ...}; lists become their string form."""
    out: dict[str, str] = {}
    for key, value in params.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        else:
            out[name] = str(value)
    return out


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """The commit of the guidepipe code that runs (``-dirty`` with local changes), or ``unknown``."""
    try:
        cmd = ["git", "describe", "--always", "--dirty", "--abbrev=40"]
        here = Path(__file__).resolve().parent
        return subprocess.run(cmd, cwd=here, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _sweep_parent_id() -> str | None:
    """The parent run id a multirun callback left in the sweep dir, if this is a multirun job."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    if not HydraConfig.initialized() or HydraConfig.get().mode != RunMode.MULTIRUN:
        return None
    path = Path(HydraConfig.get().sweep.dir) / PARENT_FILE
    return json.loads(path.read_text())["run_id"] if path.exists() else None


def store_error(uri: str, err: BaseException) -> GuidepipeError:
    """One paragraph for an MLflow store that cannot be used: what failed, and the fixes."""
    first = (str(err).strip().splitlines() or [""])[0][:300]
    what = f"MLflow could not use the tracking store {uri} ({type(err).__name__}: {first})"
    if uri.startswith("sqlite:///") and Path(_sqlite_path(uri)[0]).exists():
        db = _sqlite_path(uri)[0]
        fix = (
            f"If {db} is not a database or was left half-made by an interrupted first run, move it aside "
            "(its runs are lost to the UI) and run again, which makes a new one; or point tracking.uri at "
            "another store"
        )
    elif uri.startswith("sqlite:///"):
        fix = f"Check that {Path(_sqlite_path(uri)[0]).parent} can be written, or point tracking.uri at another store"
    else:
        fix = "Check tracking.uri (sqlite:///path.db, or http://host:port of a running `mlflow server`)"
    return GuidepipeError(f"{what}. {fix}; tracking=none runs the stage without tracking.")


def _create_sqlite_store(mlflow: Any, uri: str) -> bool:
    """A missing SQLite store is made whole under a temporary name, then linked into place: a first
    run interrupted while MLflow builds its tables left a half-made database that failed every later
    run, and two first runs at once raced on the same tables. Returns whether the store was there."""
    path, query = _sqlite_path(uri)
    db = Path(path)
    remove_dead_temporaries(db.parent, _sqlite_tmp_pattern(db))
    if db.exists():
        return True
    tmp = db.with_name(f".{db.name}.tmp-{writer_tag()}-{uuid.uuid4().hex[:8]}")
    try:
        mlflow.MlflowClient(tracking_uri=f"sqlite:///{tmp}{query}").search_experiments(max_results=1)
        try:
            os.link(tmp, db)
        except FileExistsError:
            pass  # another run made it meanwhile: theirs is as good
        except OSError:  # a filesystem without hard links: a rename, nearly as safe
            if not db.exists():
                os.replace(tmp, db)
    finally:
        tmp.unlink(missing_ok=True)
    return False


def process_tags() -> dict[str, str]:
    """The host and process a run is made in, so that a later tracker can tell that run's process
    has gone (``end_dead_runs``)."""
    return {HOST_TAG: socket.gethostname(), PID_TAG: str(os.getpid())}


def end_dead_runs(client: Any) -> list[str]:
    """Mark KILLED (ending them now) the RUNNING runs made on this host by processes that no longer
    run: a SIGKILLed stage cannot end its own run, which stayed RUNNING for good. Runs of other hosts,
    of live processes and without the tags are left alone. Returns the ids of the runs ended."""
    host = socket.gethostname().replace("'", "")
    ended = []
    with contextlib.suppress(Exception):  # a cleanup of others' runs: it never stops this stage
        runs = client.search_runs(
            [e.experiment_id for e in client.search_experiments()],
            filter_string=f"attributes.status = 'RUNNING' and tags.{HOST_TAG} = '{host}'",
        )
        for run in runs:
            pid = run.data.tags.get(PID_TAG, "")
            if pid.isdigit() and not process_alive(int(pid)):
                client.set_terminated(run.info.run_id, status="KILLED")
                ended.append(run.info.run_id)
    return ended


def _sqlite_tmp_pattern(db: Path) -> re.Pattern[str]:
    """The names of ``_create_sqlite_store``'s temporary databases (and SQLite's files beside them)."""
    host = r"(?:-(?P<host>[A-Za-z0-9-]+?))?"  # writer_tag's host (names of older versions have none)
    return re.compile(rf"\.{re.escape(db.name)}\.tmp-(?P<pid>\d+){host}-[0-9a-f]{{8}}(-journal|-wal|-shm)?")


def _sqlite_path(uri: str) -> tuple[str, str]:
    """(the database file, the URI's ``?query`` or "") of a ``sqlite:///`` URI."""
    path, sep, query = uri[len("sqlite:///") :].partition("?")
    return path, sep + query


def _check_server(uri: str, timeout: float = 5.0) -> None:
    """An http(s) store must answer within a few seconds: MLflow itself retries for minutes."""
    import ssl
    import urllib.error
    import urllib.request

    try:
        urllib.request.urlopen(uri.rstrip("/") + "/health", timeout=timeout).close()
    except urllib.error.HTTPError:
        pass  # it answered (a proxy without /health, a login): the store will say more if it is wrong
    except urllib.error.URLError as err:
        if not isinstance(err.reason, ssl.SSLError):  # TLS answered: MLflow has its own TLS settings
            raise store_error(uri, err) from None
    except (OSError, ValueError) as err:
        raise store_error(uri, err) from None


class MlflowTracker:
    """Logs to MLflow; ``run`` nests under the active run or under a multirun's parent."""

    def __init__(self, uri: str, experiment: str, root: str | Path = ".", tags: dict | None = None) -> None:
        import mlflow

        self.mlflow = mlflow
        self.tags = {k: str(v) for k, v in (tags or {}).items()}  # on every run, e.g. the experiment
        self.root = Path(root)
        self.uri = resolve_uri(uri, root)
        try:
            existed = True
            if self.uri.startswith("sqlite:///"):
                existed = _create_sqlite_store(mlflow, self.uri)
            elif self.uri.startswith(("http://", "https://")):
                _check_server(self.uri)
            mlflow.set_tracking_uri(self.uri)
            self.experiment_id = self._experiment(experiment)
        except GuidepipeError:
            raise
        except Exception as err:  # sqlalchemy, alembic, MlflowException...: none of them says what to do
            raise store_error(self.uri, err) from err
        if existed:
            end_dead_runs(mlflow.MlflowClient(self.uri))

    def _experiment(self, name: str) -> str:
        found = self.mlflow.get_experiment_by_name(name)
        if found is not None:
            return found.experiment_id
        location = None
        if self.uri.startswith("sqlite:///"):  # keep artifacts beside the db, not in the cwd
            location = (Path(_sqlite_path(self.uri)[0]).parent / "mlartifacts").as_uri()
        try:
            return self.mlflow.create_experiment(name, artifact_location=location)
        except Exception:  # another job created it at the same moment
            return self.mlflow.get_experiment_by_name(name).experiment_id

    @contextlib.contextmanager
    def run(self, name: str, tags: dict, nested: bool = False) -> Iterator[Any]:
        active = self.mlflow.active_run()
        parent = None if active is not None else _sweep_parent_id()
        tags = {
            "git_commit": git_commit(),
            **process_tags(),
            **self.tags,
            **{k: str(v) for k, v in tags.items()},
        }
        with contextlib.ExitStack() as stack:
            try:
                run = stack.enter_context(
                    self.mlflow.start_run(
                        run_name=name,
                        experiment_id=self.experiment_id,
                        nested=nested or active is not None,
                        parent_run_id=parent,
                        tags=tags,
                    )
                )
            except Exception as err:  # the store, not the stage, failed
                raise store_error(self.uri, err) from err
            try:
                yield run
            except KeyboardInterrupt:  # Ctrl-C or SIGTERM: MLflow's own exit would say FAILED
                with contextlib.suppress(Exception):  # a store that failed too: the interrupt is the news
                    self.mlflow.end_run("KILLED")
                raise

    def log_params(self, params: dict) -> None:
        self.mlflow.log_params({k: str(v)[:6000] for k, v in params.items()})

    def log_config(self, config: dict) -> None:
        """The stage's resolved config: flattened as params, whole as the artifact ``config.yaml``."""
        self.log_params(flatten(config))
        self.mlflow.log_dict(config, "config.yaml")

    def log_metrics(self, metrics: dict, step: int | None = None) -> None:
        self.mlflow.log_metrics({k: float(v) for k, v in metrics.items()}, step=step)

    def log_artifact(self, path: str | Path, artifact_path: str | None = None) -> None:
        """A file, or a folder's contents, under ``artifact_path`` (mlflow.log_artifact would nest a
        folder in its own name: gifs/gifs/...)."""
        if Path(path).is_dir():
            self.mlflow.log_artifacts(str(path), artifact_path=artifact_path)
        else:
            self.mlflow.log_artifact(str(path), artifact_path=artifact_path)

    def log_table(self, table: Any, artifact_file: str) -> None:
        self.mlflow.log_table(data=table, artifact_file=artifact_file)

    def set_tags(self, tags: dict) -> None:
        self.mlflow.set_tags({k: str(v) for k, v in tags.items()})


def make_tracker(cfg: Any) -> Tracker:
    """The tracker the ``tracking`` section asks for (``tracking=none`` or an empty uri: NullTracker)."""
    tracking = cfg.tracking
    if not tracking.enabled or not tracking.uri:
        return NullTracker()
    # experiment_name (experiment=paper_table1, ...) tags every run, to filter on in the MLflow UI
    tags = {"experiment": cfg.get("experiment_name", "default")}
    return MlflowTracker(tracking.uri, tracking.experiment, root=cfg.paths.root, tags=tags)


class MultirunParent(Callback):
    """Hydra callback: one MLflow parent run per multirun; jobs find its id in the sweep dir."""

    def on_multirun_start(self, config: Any, **kwargs: Any) -> None:
        try:
            tracker = make_tracker(config)
        except GuidepipeError:
            return  # a store that cannot be used: the first job stops with the message
        if not isinstance(tracker, MlflowTracker):
            return
        sweep_dir = Path(str(config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        overrides = " ".join(config.hydra.overrides.task)
        # Hydra keeps its own choices (hydra/launcher=local) out of the task overrides.
        launcher = str(config.hydra.runtime.choices.get("hydra/launcher", "basic"))
        tags = {
            "stage": str(config.stage),
            "sweep": overrides,
            "sweep_dir": str(sweep_dir),
            "launcher": launcher,
        }
        tags = {"git_commit": git_commit(), **process_tags(), **tracker.tags, **tags}
        client = tracker.mlflow.MlflowClient()
        run = client.create_run(tracker.experiment_id, run_name=f"{config.stage}-sweep", tags=tags)
        info = {"run_id": run.info.run_id, "uri": tracker.uri, "local": launcher in LOCAL_LAUNCHERS}
        (sweep_dir / PARENT_FILE).write_text(json.dumps(info))
        _open_sweeps.append(info)
        try:  # after the parent file: the jobs find their parent whatever happens here
            _log_sweep_config(client, run.info.run_id, config)
        except Exception as err:  # Hydra would drop the error without a word
            print(f"note: the sweep's config was not logged to its MLflow run ({type(err).__name__}: {err}).")

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        path = Path(str(config.hydra.sweep.dir)) / PARENT_FILE
        if path.exists():
            end_sweep(json.loads(path.read_text()), "FINISHED")


_open_sweeps: list[dict] = []  # parent runs this process opened and has not ended


def _log_sweep_config(client: Any, run_id: str, config: Any) -> None:
    """The sweep's config on its parent run, as a job's on its own: flattened as params (a swept key
    holds its values as given, ``128,256``, not the default the sweep config has) and whole as
    ``config.yaml``."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from mlflow.entities import Param
    from omegaconf import OmegaConf

    body = OmegaConf.to_container(config, resolve=False)
    body.pop("hydra", None)
    with contextlib.suppress(Exception):  # an interpolation only a job resolves: the config as written
        body = OmegaConf.to_container(OmegaConf.create(body), resolve=True)
    params = flatten(body)
    parsed = OverridesParser.create().parse_overrides(list(config.hydra.overrides.task))
    # named as the config's keys (``+agent.checkpoints.x`` is agent.checkpoints.x; MLflow refuses a +)
    params |= {o.key_or_group: o.input_line.split("=", 1)[1] for o in parsed if o.is_sweep_override()}
    items = [Param(k, str(v)[:6000]) for k, v in params.items()]
    for start in range(0, len(items), 100):  # MLflow takes at most 100 params a request
        client.log_batch(run_id, params=items[start : start + 100])
    client.log_dict(run_id, body, "config.yaml")


def end_sweep(info: dict, status: str) -> None:
    """End a multirun's parent run as FINISHED, FAILED or KILLED. A sweep stopped early on this machine
    also ends its jobs' runs that are still open as KILLED: joblib kills its workers outright, so their
    runs would stay RUNNING for good (a cluster's jobs may still be running, and end their own)."""
    import mlflow

    client = mlflow.MlflowClient(tracking_uri=info["uri"])
    if status != "FINISHED" and info.get("local"):
        parent = client.get_run(info["run_id"])
        children = client.search_runs(
            [parent.info.experiment_id],
            filter_string=f"tags.mlflow.parentRunId = '{info['run_id']}' and attributes.status = 'RUNNING'",
        )
        for child in children:
            client.set_terminated(child.info.run_id, status="KILLED")
    client.set_terminated(info["run_id"], status=status)
    if info in _open_sweeps:
        _open_sweeps.remove(info)


def end_open_sweeps(status: str) -> list[dict]:
    """A sweep that stopped early (a job failed, Ctrl-C): its parent would stay RUNNING for good.
    Returns the sweeps ended."""
    ended = []
    for info in list(_open_sweeps):
        with contextlib.suppress(Exception):  # the store may be what failed; the job's error is the news
            end_sweep(info, status)
            ended.append(info)
    return ended
