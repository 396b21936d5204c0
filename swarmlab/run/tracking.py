"""MLflow tracking (`logger=mlflow`, the default).

The store defaults to an embedded SQLite file, `sqlite:///outputs/mlflow.db`, with
artifacts under `outputs/mlartifacts` (the experiment is created with that artifact
location, else MLflow drops them into ./mlruns). `logger.tracking_uri` or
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
import json
import os
import random
import subprocess
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from swarmlab.core.contracts import Logger
from swarmlab.core.errors import ConfigError
from swarmlab.run.naming import overrides_hash, run_name, run_overrides
from swarmlab.core.registry import GROUPS, loggers

DEFAULT_URI = "sqlite:///outputs/mlflow.db"
DEFAULT_ARTIFACTS = "outputs/mlartifacts"
PARENT_ENV = "SWARMLAB_MLFLOW_PARENT"
COMPONENT_TAGS = tuple(g for g in GROUPS if g != "logger")
ARTIFACTS = (".hydra/config.yaml", ".hydra/overrides.yaml", "history.jsonl", "best_genome.json", "best_network.json",
             "summary.json")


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
                  f"logger.{key}", "a positive finite number of seconds", v)
        check(bool(self.experiment_name and self.experiment_name.strip()), "logger.experiment_name",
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

    lock = FileLock(str(db) + ".lock", mode=0o666)
    try:
        lock.acquire(timeout=seconds)
    except Timeout:
        raise ConfigError(f"logger.tracking_uri: the MLflow store {db} stayed locked for {seconds:g} s "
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


def check_store_dir(cfg: MlflowConfig) -> None:
    """A SQLite store's directory can be created and written, and the store passes the quick
    checks of `swarmlab.run.validate.check_store`; raises ConfigError in one line."""
    from swarmlab.run.validate import check_store

    db = _sqlite_path(resolve_uri(cfg))
    if db is not None:
        parent = db.parent if str(db.parent) else Path(".")
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"logger.tracking_uri: cannot create the store directory {parent} ({exc.strerror})") from None
        if not os.access(parent, os.W_OK) or (db.exists() and not os.access(db, os.W_OK)):
            raise ConfigError(f"logger.tracking_uri: the MLflow store {db} is not writable")
    check_store(cfg)  # a bad URI or file fails in one line, at once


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
        raise ConfigError(f"logger.tracking_uri: MLflow store {uri} is not reachable ({first[:200]})") from None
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


def flatten(d: Any, prefix: str = "") -> dict[str, str]:
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(flatten(v, f"{prefix}{k}."))
    else:
        out[prefix[:-1]] = json.dumps(d) if isinstance(d, (list, tuple)) else str(d)
    return out


@loggers.register("mlflow", MlflowConfig)
class MlflowLogger(Logger):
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
            history = self._retry(self.client.get_metric_history, run_id, "best")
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
        tags["overrides_hash"] = overrides_hash(run_overrides(run_dir)) or "none"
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

    def finish(self, status: str, run_dir: Path) -> None:
        if self.run_id is None:
            return
        run_dir = Path(run_dir)
        try:
            for rel in ARTIFACTS:
                p = run_dir / rel
                if p.is_file():
                    self._retry(self.client.log_artifact, self.run_id, str(p),
                                artifact_path=str(Path(rel).parent) if "/" in rel else None)
            figures = run_dir / "figures"
            if figures.is_dir():
                self._retry(self.client.log_artifacts, self.run_id, str(figures), artifact_path="figures")
        finally:  # the status is what matters most: set it even when an artifact could not be copied
            self._retry(self.client.set_terminated, self.run_id, status=status)


def log_metrics(logger, values: dict, step: int = 0) -> None:
    """Log numbers to a logger's MLflow run in one batch (nothing for other loggers)."""
    client, run_id = getattr(logger, "client", None), getattr(logger, "run_id", None)
    if client is None or run_id is None or not values:
        return
    import time

    from mlflow.entities import Metric

    ts = int(time.time() * 1000)
    client.log_batch(run_id, metrics=[Metric(k, float(v), ts, step) for k, v in values.items()])


def log_artifact(logger, path: Path, artifact_path: str | None = None) -> None:
    """Attach a file to a logger's MLflow run (nothing for other loggers)."""
    client, run_id = getattr(logger, "client", None), getattr(logger, "run_id", None)
    if client is not None and run_id is not None and Path(path).is_file():
        client.log_artifact(run_id, str(path), artifact_path=artifact_path)


def log_figure(client, run_id: str, figure, artifact_file: str) -> None:
    """A matplotlib figure as an artifact of an MLflow run (`MlflowClient.log_figure`)."""
    client.log_figure(run_id, figure, artifact_file)


class SweepCallback(Callback):
    """Create the store, the experiment and the sweep's parent run once, before the jobs start."""

    def __init__(self) -> None:
        self.client = None
        self.parent_id: str | None = None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        if config.get("logger") is None or config.logger.get("name") != "mlflow":
            return
        cfg = MlflowConfig(**{k: v for k, v in OmegaConf.to_container(config.logger, resolve=False).items()})
        self.client = client_for(cfg)
        exp_id = experiment_id(self.client, cfg)
        overrides = " ".join(config.hydra.overrides.task) if "hydra" in config else ""
        run = retry(self.client.create_run, exp_id, run_name=f"sweep {overrides}"[:250],
                    tags={"sweep": "parent", "overrides": overrides[:5000]}, seconds=cfg.lock_seconds)
        self.parent_id = run.info.run_id
        os.environ[PARENT_ENV] = self.parent_id
        atexit.register(self._fail_if_unfinished)  # a crashed sweep never reaches on_multirun_end

    def _fail_if_unfinished(self) -> None:
        if self.parent_id is not None:
            try:
                self.client.set_terminated(self.parent_id, status="FAILED")
            except Exception:  # the store is gone: nothing left to mark
                pass

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        if self.parent_id is not None:
            retry(self.client.set_terminated, self.parent_id, status="FINISHED")
            self.parent_id = None
            os.environ.pop(PARENT_ENV, None)
