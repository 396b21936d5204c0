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
"""
from __future__ import annotations

import atexit
import json
import os
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from swarmlab.contracts import Logger
from swarmlab.errors import ConfigError
from swarmlab.naming import overrides_hash, run_name, run_overrides
from swarmlab.registry import GROUPS, loggers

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


def client_for(cfg: MlflowConfig):
    """A client on a store that is known to answer; raises ConfigError in one line otherwise."""
    uri = resolve_uri(cfg)
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "0")
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_TIMEOUT", str(int(cfg.timeout_seconds)))
    db = _sqlite_path(uri)
    if db is not None:
        parent = db.parent if str(db.parent) else Path(".")
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"logger.tracking_uri: cannot create the store directory {parent} ({exc.strerror})") from None
        if not os.access(parent, os.W_OK) or (db.exists() and not os.access(db, os.W_OK)):
            raise ConfigError(f"logger.tracking_uri: the MLflow store {db} is not writable")
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=uri)
    try:
        client.search_experiments(max_results=1)
    except Exception as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(f"logger.tracking_uri: MLflow store {uri} is not reachable ({first[:200]})") from None
    return client


def experiment_id(client, cfg: MlflowConfig) -> str:
    exp = client.get_experiment_by_name(cfg.experiment_name)
    if exp is not None:
        return exp.experiment_id
    try:
        return client.create_experiment(cfg.experiment_name,
                                        artifact_location=_artifact_location(cfg, resolve_uri(cfg)))
    except Exception:  # created meanwhile by a parallel job
        exp = client.get_experiment_by_name(cfg.experiment_name)
        if exp is None:
            raise
        return exp.experiment_id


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
        self.client = client_for(cfg)  # fail early: before any compute
        self.run_id: str | None = None

    def start(self, cfg: DictConfig, run_dir: Path, configs: dict, run_id: str | None = None) -> str:
        from mlflow.entities import Param
        from mlflow.utils.mlflow_tags import MLFLOW_PARENT_RUN_ID, MLFLOW_RUN_NAME

        if run_id:  # resume: continue the same run
            self.client.update_run(run_id, status="RUNNING")
            self.run_id = run_id
            return run_id
        exp_id = experiment_id(self.client, self.cfg)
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
        run = self.client.create_run(exp_id, tags=tags, run_name=name)
        self.run_id = run.info.run_id
        params = flatten(OmegaConf.to_container(cfg, resolve=True))
        items = [Param(k, v[:6000]) for k, v in sorted(params.items())]
        for i in range(0, len(items), 100):  # log_batch takes at most 100 params
            self.client.log_batch(self.run_id, params=items[i:i + 100])
        return self.run_id

    def log_epoch(self, epoch: int, record: dict) -> None:
        import time

        from mlflow.entities import Metric

        ts = int(time.time() * 1000)
        metrics = [Metric(k, float(v), ts, epoch) for k, v in record.items()
                   if k not in ("epoch", "fitness") and isinstance(v, (int, float))]
        self.client.log_batch(self.run_id, metrics=metrics)

    def finish(self, status: str, run_dir: Path) -> None:
        if self.run_id is None:
            return
        run_dir = Path(run_dir)
        for rel in ARTIFACTS:
            p = run_dir / rel
            if p.is_file():
                self.client.log_artifact(self.run_id, str(p), artifact_path=str(Path(rel).parent) if "/" in rel else None)
        figures = run_dir / "figures"
        if figures.is_dir():
            self.client.log_artifacts(self.run_id, str(figures), artifact_path="figures")
        self.client.set_terminated(self.run_id, status=status)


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
        run = self.client.create_run(exp_id, run_name=f"sweep {overrides}"[:250],
                                     tags={"sweep": "parent", "overrides": overrides[:5000]})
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
            self.client.set_terminated(self.parent_id, status="FINISHED")
            self.parent_id = None
            os.environ.pop(PARENT_ENV, None)
