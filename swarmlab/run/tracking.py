"""MLflow tracking: the `mlflow` reporter's store, run and sweeps (on by default; `~reporter.mlflow` turns it off).

The store defaults to an embedded SQLite file, `sqlite:///outputs/mlflow.db`, with
artifacts under `outputs/mlartifacts` (the experiment is created with that artifact
location, else MLflow drops them into ./mlruns). `reporter.mlflow.tracking_uri` or
$MLFLOW_TRACKING_URI override it.

Everything goes through an explicit `MlflowClient` and run id, never the fluent API's
process-global active run: Hydra's joblib launcher reuses worker processes across jobs.
For sweeps, `SweepCallback` creates the store, the experiment and one parent run before
any job starts (parallel jobs creating a fresh SQLite store at once lose runs) and hands
the parent's id to the jobs through $SWARMLAB_MLFLOW_PARENT (MLFLOW_RUN_ID would
override the parent link, so it is never set).

Any number of processes may share one store. For a SQLite store, creating and migrating
it (the first query of a client) and creating the experiment happen under an
inter-process file lock next to the database (`<db>.lock`), and every write is retried
with backoff while SQLite answers "database is locked".
"""
from __future__ import annotations

import atexit
import contextlib
import os
import random
import re
import subprocess
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from swarmlab.core.errors import ConfigError
from swarmlab.core.registry import GROUPS
from swarmlab.run.naming import flatten, overrides_hash, plugin_digests, run_name, run_overrides

DEFAULT_URI = "sqlite:///outputs/mlflow.db"
DEFAULT_ARTIFACTS = "outputs/mlartifacts"
PARENT_ENV = "SWARMLAB_MLFLOW_PARENT"
INTERRUPTED = False  # set by the command line when a sweep is interrupted (its runs end KILLED, not FAILED)
COMPONENT_TAGS = tuple(g for g in GROUPS if g != "reporter")
SQLITE_HEADER = b"SQLite format 3\x00"
STORE_SCHEMES = ("sqlite", "file", "http", "https", "postgresql", "mysql", "mssql", "databricks", "databricks-uc")


@dataclass
class MlflowConfig:
    name: str = "mlflow"
    tracking_uri: str | None = None  # None: $MLFLOW_TRACKING_URI, else sqlite:///outputs/mlflow.db
    artifact_location: str | None = None  # None: outputs/mlartifacts (for a local store)
    experiment_name: str = "swarmlab"
    run_name: str | None = None
    timeout_seconds: float = 10.0  # a tracking server that does not answer in time fails the run early
    lock_seconds: float = 300.0  # longest wait for the store's lock / a locked SQLite database

    def __post_init__(self) -> None:
        import math

        from swarmlab.core.errors import check

        for key in ("timeout_seconds", "lock_seconds"):
            v = getattr(self, key)
            check(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0,
                  f"reporter.mlflow.{key}", "a positive finite number of seconds", v)
        check(bool(self.experiment_name and self.experiment_name.strip()), "reporter.mlflow.experiment_name",
              "a non-empty name", self.experiment_name)


def resolve_uri(cfg: MlflowConfig) -> str:
    return cfg.tracking_uri or os.environ.get("MLFLOW_TRACKING_URI") or DEFAULT_URI


def _artifact_location(cfg: MlflowConfig, uri: str) -> str | None:
    if cfg.artifact_location:
        return Path(cfg.artifact_location).resolve().as_uri() if "://" not in cfg.artifact_location else cfg.artifact_location
    if uri.startswith("sqlite:") or uri.startswith("file:"):
        return Path(DEFAULT_ARTIFACTS).resolve().as_uri()
    return None  # a tracking server decides


def _sqlite_path(uri: str) -> Path | None:
    if not uri.startswith("sqlite:///"):
        return None
    return Path(uri[len("sqlite:///"):])


@contextlib.contextmanager
def store_lock(uri: str, seconds: float = 300.0):
    """Hold the inter-process lock of a SQLite store (no-op for other stores)."""
    db = _sqlite_path(uri)
    if db is None:
        yield
        return
    from filelock import FileLock, Timeout

    lock = FileLock(str(db) + ".lock")  # 0666 less the umask, like every file swarmlab makes
    try:
        lock.acquire(timeout=seconds)
    except Timeout:
        raise ConfigError(f"reporter.mlflow.tracking_uri: the MLflow store {db} stayed locked for {seconds:g} s "
                          f"(lock file {db}.lock)") from None
    try:
        yield
    finally:
        lock.release()


def _locked(exc: BaseException) -> bool:
    text = f"{type(exc).__name__} {exc}".lower()
    return "database is locked" in text or "database is busy" in text or "database table is locked" in text


def retry(fn, *args, seconds: float = 300.0, **kwargs):
    """Call fn, retrying with exponential backoff (and jitter) while SQLite says it is locked."""
    deadline = time.monotonic() + seconds
    delay = 0.05
    while True:
        try:
            return fn(*args, **kwargs)
        except Exception as exc:
            if not _locked(exc) or time.monotonic() + delay > deadline:
                raise
            time.sleep(delay * (0.5 + random.random()))
            delay = min(delay * 2, 2.0)


# the schemes of MLflow's artifact repositories (mlflow.store.artifact.artifact_repository_registry,
# MLflow 3; tests/test_tracking.py compares): read here without importing MLflow, seconds at a start
ARTIFACT_SCHEMES = ("file", "s3", "gs", "wasbs", "abfss", "ftp", "sftp", "hdfs", "viewfs", "dbfs", "http", "https",
                    "mlflow-artifacts", "runs", "models", "b2", "r2")


def is_mlflow_db(db: Path) -> bool:
    """An empty SQLite file (MLflow makes its tables) or one that holds MLflow's tables; read only."""
    import sqlite3

    try:
        con = sqlite3.connect(f"{db.absolute().as_uri()}?mode=ro", uri=True, timeout=5)
        try:
            tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        finally:
            con.close()
    except sqlite3.Error:
        return True  # locked or damaged: MLflow's own error names it when the run opens the store
    return not tables or {"experiments", "runs"} <= tables


def check_store_dir(cfg: MlflowConfig) -> None:
    """A SQLite store's directory can be created and written, and the store passes the quick
    checks of `check_store`; raises ConfigError in one line."""

    db = _sqlite_path(resolve_uri(cfg))
    if db is not None:
        parent = db.parent if str(db.parent) else Path(".")
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"reporter.mlflow.tracking_uri: cannot create the store directory {parent} ({exc.strerror})") from None
        if not os.access(parent, os.W_OK) or (db.exists() and not os.access(db, os.W_OK)):
            raise ConfigError(f"reporter.mlflow.tracking_uri: the MLflow store {db} is not writable")
    check_store(cfg)  # a bad URI or file fails in one line, at once


def check_store(cfg: MlflowConfig) -> None:
    """Quick checks of the tracking store an MLflow config names (no MLflow import, no network)."""
    from swarmlab.core.files import check_creatable

    uri = resolve_uri(cfg)
    field = "reporter.mlflow.tracking_uri" if cfg.tracking_uri else "$MLFLOW_TRACKING_URI" \
        if os.environ.get("MLFLOW_TRACKING_URI") else "reporter.mlflow.tracking_uri"
    m = re.match(r"^([A-Za-z][A-Za-z0-9+.-]*):", uri)
    scheme = m.group(1).lower() if m else ""
    base = scheme.split("+", 1)[0]
    if base not in STORE_SCHEMES:
        raise ConfigError(f"{field}: {uri!r} is not an MLflow store URI; expected sqlite:///PATH, http(s)://HOST "
                          f"or a database URI ({', '.join(STORE_SCHEMES)})")
    if base == "sqlite":
        db = _sqlite_path(uri)
        if db is None or not str(db):
            raise ConfigError(f"{field}: {uri!r}: expected sqlite:///PATH/mlflow.db (three slashes, then a path)")
        if str(db) in (":memory:", "") or str(db).startswith("file::memory:"):
            raise ConfigError(f"{field}: {uri!r} is an in-memory database, which keeps nothing after the run; "
                              f"expected sqlite:///PATH/mlflow.db")
        if db.is_symlink() and not db.exists():
            raise ConfigError(f"{field}: the MLflow store {db} is a dangling symbolic link (to {os.readlink(db)})")
        if db.is_dir():
            raise ConfigError(f"{field}: the MLflow store {db} is a directory, expected a SQLite file")
        if db.exists() and not db.is_file():
            raise ConfigError(f"{field}: the MLflow store {db} is not a regular file (a device, fifo or socket)")
        if db.exists():
            try:
                with open(db, "rb") as f:
                    head = f.read(16)
            except OSError as exc:
                raise ConfigError(f"{field}: the MLflow store {db} cannot be read ({exc.strerror})") from None
            if head and head != SQLITE_HEADER:
                raise ConfigError(f"{field}: the MLflow store {db} is not a SQLite database")
            if head and not is_mlflow_db(db):  # MLflow would add its tables to another program's database
                raise ConfigError(f"{field}: {db} is a SQLite database of another program (it has tables, none "
                                  f"of them MLflow's); name a new file or an MLflow store")
            if not os.access(db, os.W_OK):
                raise ConfigError(f"{field}: the MLflow store {db} is not writable")
        parent = db.parent if str(db.parent) else Path(".")
        check_creatable(field, parent, "the store directory")
        if (parent / (db.name + ".lock")).is_dir():
            raise ConfigError(f"{field}: the store's lock file {db}.lock is a directory")
    if base in ("http", "https"):
        from urllib.parse import urlparse

        url = urlparse(uri)
        if not url.hostname:
            raise ConfigError(f"{field}: {uri!r}: expected http(s)://HOST[:PORT]")
        import socket

        try:  # a server that does not accept connections fails now, in seconds, not at the first write
            port = url.port or (443 if base == "https" else 80)
            socket.create_connection((url.hostname, port), timeout=min(float(cfg.timeout_seconds), 10.0)).close()
        except (OSError, ValueError) as exc:
            raise ConfigError(f"{field}: the MLflow server {uri} does not answer ({getattr(exc, 'strerror', None) or exc})") from None
    art = _artifact_location(cfg, uri)
    art_scheme = art.split("://", 1)[0].lower() if art and "://" in art else "file"
    if art_scheme not in ARTIFACT_SCHEMES:
        raise ConfigError(f"reporter.mlflow.artifact_location: {art!r}: MLflow stores no artifacts at {art_scheme}://; "
                          f"expected a folder or one of {', '.join(s + '://' for s in ARTIFACT_SCHEMES)}")
    if cfg.artifact_location and "://" not in cfg.artifact_location:  # the path as given: a link in it is not followed
        check_creatable("reporter.mlflow.artifact_location", Path(cfg.artifact_location), "the artifact location")
    if art and art.startswith("file:"):
        from urllib.parse import unquote, urlparse

        check_creatable("reporter.mlflow.artifact_location", Path(unquote(urlparse(art).path)), "the artifact location")


# ------------------------------------------------------------------------------------- resume, run dir


def client_for(cfg: MlflowConfig):
    """A client on a store that is known to answer; raises ConfigError in one line otherwise."""
    from mlflow.tracking import MlflowClient

    uri = resolve_uri(cfg)
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "0")
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_TIMEOUT", str(int(cfg.timeout_seconds)))
    check_store_dir(cfg)  # (store creation's INFO lines are kept off the terminal by swarmlab.run.terminal)
    try:
        with store_lock(uri, cfg.lock_seconds):  # store creation and migration: one process at a time
            client = MlflowClient(tracking_uri=uri)
            retry(client.search_experiments, max_results=1, seconds=cfg.lock_seconds)
    except ConfigError:
        raise
    except Exception as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(f"reporter.mlflow.tracking_uri: MLflow store {uri} is not reachable ({first[:200]})") from None
    return client


def experiment_id(client, cfg: MlflowConfig) -> str:
    exp = retry(client.get_experiment_by_name, cfg.experiment_name, seconds=cfg.lock_seconds)
    if exp is not None:
        return exp.experiment_id
    uri = resolve_uri(cfg)
    with store_lock(uri, cfg.lock_seconds):
        exp = retry(client.get_experiment_by_name, cfg.experiment_name, seconds=cfg.lock_seconds)
        if exp is not None:  # created meanwhile by another process
            return exp.experiment_id
        return retry(client.create_experiment, cfg.experiment_name,
                     artifact_location=_artifact_location(cfg, uri), seconds=cfg.lock_seconds)


def git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).resolve().parent,
                             capture_output=True, text=True, timeout=5)
        return (out.stdout.strip() or None) if out.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


class Tracker:
    """One run in an MLflow store, through an explicit client and run id (the `mlflow` reporter's)."""

    def __init__(self, cfg: MlflowConfig, **_):
        self.cfg = cfg
        self.run_id: str | None = None
        self.last_step = 0  # the last metric step the store holds for this run
        # Importing MLflow and opening (or creating) the store take seconds: do it in a thread
        # while the episode kernel loads; `start`, before any compute, waits for it and raises
        # its error (fail early). The quick store checks run here, at once.
        check_store_dir(cfg)
        self._client = None
        self._error: BaseException | None = None
        self._opening = threading.Thread(target=self._open, name="mlflow-store", daemon=True)
        self._opening.start()

    def _open(self) -> None:
        try:
            self._client = client_for(self.cfg)
        except BaseException as exc:  # noqa: BLE001 -- re-raised by `client`, in the main thread
            self._error = exc

    @property
    def client(self):
        self._opening.join()
        if self._error is not None:
            raise self._error
        return self._client

    def _retry(self, fn, *args, **kwargs):
        return retry(fn, *args, seconds=self.cfg.lock_seconds, **kwargs)

    def start(self, cfg: DictConfig, run_dir: Path, configs: dict, run_id: str | None = None) -> str:
        client = self.client  # first: importing MLflow here while the thread imports it can deadlock or fail
        from mlflow.entities import Param
        from mlflow.utils.mlflow_tags import MLFLOW_PARENT_RUN_ID, MLFLOW_RUN_NAME

        run_dir = Path(run_dir).absolute()
        exp_id = experiment_id(client, self.cfg)
        self.mark_orphans(exp_id, run_dir, keep=run_id)
        if run_id and not self._exists(run_id):
            run_id = None  # the checkpoint's run is not in this store: record the rest as a new run
        if run_id:  # resume: continue the same run, from the step after the last one the store holds
            self._retry(self.client.update_run, run_id, status="RUNNING")
            history = self._retry(self.client.get_metric_history, run_id, "train/best")
            self.last_step = max((m.step for m in history), default=0)
            self.run_id = run_id
            return run_id
        tags = {c: configs[c].name for c in COMPONENT_TAGS if c in configs}
        tags.update({"seed": str(cfg.seed), "run_dir": str(run_dir)})
        tags.update({str(k): str(v) for k, v in (cfg.get("tags") or {}).items()})
        commit = git_commit()
        if commit:
            tags["mlflow.source.git.commit"] = commit
        name = self.cfg.run_name or run_name(cfg, run_overrides(run_dir))
        plugins = plugin_digests(cfg)
        tags.update({f"plugin.{m}": d for m, d in plugins.items()})  # the source each plugin had
        tags["overrides_hash"] = overrides_hash(run_overrides(run_dir), plugins) or "none"
        tags[MLFLOW_RUN_NAME] = name
        parent = os.environ.get(PARENT_ENV)
        if parent:
            tags[MLFLOW_PARENT_RUN_ID] = parent
        run = self._retry(self.client.create_run, exp_id, tags=tags, run_name=name)
        self.run_id = run.info.run_id
        self.last_step = 0
        params = flatten(OmegaConf.to_container(cfg, resolve=True))
        items = [Param(k, v[:6000]) for k, v in sorted(params.items())]
        for i in range(0, len(items), 100):  # log_batch takes at most 100 params
            self._retry(self.client.log_batch, self.run_id, params=items[i:i + 100])
        return self.run_id

    def _exists(self, run_id: str) -> bool:
        try:
            self._retry(self.client.get_run, run_id)
            return True
        except Exception:
            return False

    def mark_orphans(self, exp_id: str, run_dir: Path, keep: str | None = None) -> list[str]:
        """Runs of this directory still marked RUNNING belong to processes that died: mark them FAILED.
        (The run directory is locked by the caller, so no live process owns them.)"""
        quoted = str(run_dir).replace("'", "\\'")
        runs = self._retry(self.client.search_runs, [exp_id],
                           filter_string=f"tags.run_dir = '{quoted}' and attributes.status = 'RUNNING'")
        orphans = [r.info.run_id for r in runs if r.info.run_id != keep]
        for rid in orphans:
            self._retry(self.client.set_terminated, rid, status="FAILED")
            self._retry(self.client.set_tag, rid, "swarmlab.orphaned", "the process died; the directory was reused")
        return orphans

    def log_epoch(self, epoch: int, record: dict) -> None:
        from mlflow.entities import Metric

        if epoch <= self.last_step:  # re-run after a resume: the store already holds this step
            return
        ts = int(time.time() * 1000)
        metrics = [Metric(k, float(v), ts, epoch) for k, v in record.items()
                   if k not in ("epoch", "fitness") and isinstance(v, (int, float)) and not isinstance(v, bool)]
        self._retry(self.client.log_batch, self.run_id, metrics=metrics)
        self.last_step = epoch

    def set_tags(self, tags: dict) -> None:
        if self.run_id is not None:
            for k, v in tags.items():
                self._retry(self.client.set_tag, self.run_id, k, str(v))

    def log_metrics(self, values: dict, step: int = 0) -> None:
        """Numbers outside the epoch records (the test scores), in one batch."""
        from mlflow.entities import Metric

        if self.run_id is None or not values:
            return
        ts = int(time.time() * 1000)
        self._retry(self.client.log_batch, self.run_id,
                    metrics=[Metric(k, float(v), ts, step) for k, v in values.items()])

    def finish(self, status: str, run_dir: Path, artifacts=()) -> None:
        """Archive the run's files (`artifacts`: paths, kept at their place under run_dir), then set the status."""
        if self.run_id is None:
            return
        run_dir = Path(run_dir)
        try:
            for p in dict.fromkeys(Path(a) for a in artifacts):
                if p.is_file():
                    try:
                        parent = str(p.absolute().parent.relative_to(run_dir.absolute()))
                    except ValueError:
                        parent = "."
                    self._retry(self.client.log_artifact, self.run_id, str(p),
                                artifact_path=None if parent == "." else parent)
        finally:  # the status is what matters most: set it even when an artifact could not be copied
            self._retry(self.client.set_terminated, self.run_id, status=status)


def log_figure(client, run_id: str, figure, artifact_file: str) -> None:
    """A matplotlib figure as an artifact of an MLflow run (`MlflowClient.log_figure`)."""
    client.log_figure(run_id, figure, artifact_file)


class SweepCallback(Callback):
    """Create the store, the experiment and the sweep's parent run once, before the jobs start."""

    def __init__(self) -> None:
        self.client = None
        self.parent_id: str | None = None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        node = (config.get("reporter") or {}).get("mlflow")
        if node is None:
            return
        cfg = MlflowConfig(**{k: v for k, v in OmegaConf.to_container(node, resolve=True).items()})
        self.client = client_for(cfg)
        exp_id = experiment_id(self.client, cfg)
        overrides = " ".join(config.hydra.overrides.task) if "hydra" in config else ""
        run = retry(self.client.create_run, exp_id, run_name=f"sweep {overrides}"[:250],
                    tags={"sweep": "parent", "overrides": overrides[:5000]}, seconds=cfg.lock_seconds)
        self.parent_id = run.info.run_id
        os.environ[PARENT_ENV] = self.parent_id
        atexit.register(self._fail_if_unfinished)  # a crashed sweep never reaches on_multirun_end

    def _fail_if_unfinished(self) -> None:
        """The sweep ends without on_multirun_end (an interrupt, a crash): the parent and every
        child still RUNNING (a job whose process was stopped before it could say so) are marked,
        KILLED after an interrupt, else FAILED."""
        if self.parent_id is not None:
            status = "KILLED" if INTERRUPTED else "FAILED"
            try:
                for child in self.client.search_runs(
                        [self.client.get_run(self.parent_id).info.experiment_id],
                        filter_string=f"tags.mlflow.parentRunId = '{self.parent_id}' and attributes.status = 'RUNNING'"):
                    self.client.set_terminated(child.info.run_id, status=status)
                self.client.set_terminated(self.parent_id, status=status)
            except Exception:  # the store is gone: nothing left to mark
                pass

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        if self.parent_id is not None:
            try:
                log_study(self.client, self.parent_id, config)
            except Exception as exc:  # the jobs' runs hold every number; the study is a summary of them
                import warnings

                from swarmlab.core.errors import one_line

                warnings.warn(f"the sweep's study was not logged to MLflow run {self.parent_id}: {one_line(exc)}",
                              stacklevel=1)
            retry(self.client.set_terminated, self.parent_id, status="FINISHED")
            self.parent_id = None
            os.environ.pop(PARENT_ENV, None)


def swept_keys(config: DictConfig) -> list[str]:
    """The parameters a sweep varies: its sweeper's search space and the command's sweeps."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    keys = [str(k) for k in (OmegaConf.select(config, "hydra.sweeper.params", default=None) or {})]
    task = list(OmegaConf.select(config, "hydra.overrides.task", default=None) or [])
    for o in OverridesParser.create().parse_overrides([str(t) for t in task]):
        if o.is_sweep_override():
            keys.append(o.get_key_element().lstrip("+~"))
    return list(dict.fromkeys(keys))


def study_rows(client, parent_id: str, keys: list[str]) -> list[dict]:
    """One row per trial (child run) of a sweep: its swept values, objective and scores per set."""
    exp_id = client.get_run(parent_id).info.experiment_id
    children = client.search_runs([exp_id], filter_string=f"tags.mlflow.parentRunId = '{parent_id}'",
                                  max_results=50000, order_by=["attributes.start_time ASC"])
    rows = []
    for r in children:
        m, tags = r.data.metrics, r.data.tags
        rows.append({"run_id": r.info.run_id, "run_name": tags.get("mlflow.runName", ""), "status": r.info.status,
                     **{k: r.data.params.get(k) for k in keys},
                     "objective": tags.get("objective"), "objective_value": m.get("objective"),
                     "train": m.get("best/train"), "validation": m.get("best/validation"),
                     "test_mean": m.get("test/mean")})
    return rows


def log_study(client, parent_id: str, config: DictConfig) -> dict:
    """The sweep's study on its parent run: the objective's name, the direction, the best trial's
    parameters and value (Optuna's own optimization_results.yaml where the sweeper wrote one),
    and one row per trial with its swept values (study/trials.json, study/trials.csv)."""
    keys = swept_keys(config)
    rows = study_rows(client, parent_id, keys)
    direction = OmegaConf.select(config, "hydra.sweeper.direction", default="maximize")
    direction = str(direction[0] if isinstance(direction, (list, tuple)) or OmegaConf.is_list(direction) else direction)
    names = sorted({r["objective"] for r in rows if r["objective"]})
    scored = [r for r in rows if r["objective_value"] is not None]
    best = None
    if scored:
        pick = min if direction.lower().startswith("min") else max
        best = pick(scored, key=lambda r: r["objective_value"])
    best_params = {k: best[k] for k in keys} if best else {}
    best_value = best["objective_value"] if best else None
    results = Path(str(OmegaConf.select(config, "hydra.sweep.dir", default="."))) / "optimization_results.yaml"
    if results.is_file():  # the sweeper's own answer wins (Optuna)
        saved = OmegaConf.to_container(OmegaConf.load(results))
        if isinstance(saved, dict) and "best_params" in saved:
            best_params, best_value = {str(k): v for k, v in saved["best_params"].items()}, saved.get("best_value")
    from mlflow.entities import Metric, Param

    params = [Param("study.objective", ",".join(names) or "none"), Param("study.direction", direction),
              Param("study.trials", str(len(rows))), Param("study.swept", ",".join(keys)[:6000])]
    params += [Param(f"best.{k}", str(v)[:6000]) for k, v in best_params.items()]
    metrics = [Metric("best_value", float(best_value), int(time.time() * 1000), 0)] if best_value is not None else []
    retry(client.log_batch, parent_id, params=params[:100], metrics=metrics)
    retry(client.set_tag, parent_id, "objective", ",".join(names) or "none")
    columns = list(rows[0]) if rows else ["run_id", *keys, "objective", "objective_value", "test_mean"]
    table = {c: [r.get(c) for r in rows] for c in columns}
    retry(client.log_dict, parent_id, table, "study/trials.json")
    import csv
    import io

    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows({c: ("" if r.get(c) is None else r.get(c)) for c in columns} for r in rows)
    retry(client.log_text, parent_id, buf.getvalue(), "study/trials.csv")
    return {"objective": names, "best_params": best_params, "best_value": best_value, "rows": rows}
