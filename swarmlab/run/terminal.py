"""What a run prints: Hydra callbacks for a quiet terminal and the sweep's summary table.

`Quiet` (listed first in conf/config.yaml): unless `verbose=true`, third-party INFO lines
(MLflow's store creation, alembic, matplotlib's font cache, dask / distributed, numba)
stay out of the terminal, in the sweep's parent process and in every job, so a run
prints only swarmlab's progress bar and result line. Warnings and errors still show;
Hydra's log file in the run directory (swarmlab.log, made when something is logged) keeps
the INFO lines of loggers left at INFO.

`SweepSummary`: at the end of a sweep, one line per job (run name, best fitness, held-out
mean, epochs, wall time) read from the jobs' summary.json files.
"""
from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

NOISY = ("mlflow", "alembic", "matplotlib", "distributed", "dask", "numba", "urllib3", "PIL", "huey",
         "asyncio", "tornado", "bokeh", "sqlalchemy")


def groups_help() -> str:
    """`group: option, ...` for every config group of the running app, as `--help` shows them: the
    `base_*` schemas that YAML options extend are left out (resolver `swarmlab_groups`)."""
    from hydra.core.global_hydra import GlobalHydra

    loader = GlobalHydra.instance().config_loader()
    lines = []
    for group in sorted(loader.list_groups("")):
        if group == "hydra":
            continue
        options = [o for o in loader.get_group_options(group) if not o.startswith("base_")]
        lines.append(f"{group}: {', '.join(options)}")
    return "\n".join(lines)


JOB_DIRNAME_MAX = 120


def job_dirname(override_dirname: str) -> str:
    """A sweep job's folder name from its overrides (`hydra.sweep.subdir`): path separators and
    Hydra's escapes made plain, so a value such as a path does not nest folders, and at most
    JOB_DIRNAME_MAX characters (a longer name keeps its start and a hash of the whole): the
    swept values of a sampling sweeper, 17 digits each, passed the file system's 255."""
    import hashlib

    name = str(override_dirname).replace("\\", "").replace("/", "_")
    if len(name) > JOB_DIRNAME_MAX:
        name = name[:JOB_DIRNAME_MAX - 7] + "~" + hashlib.sha1(str(override_dirname).encode()).hexdigest()[:6]
    return name


def register_resolvers() -> None:
    """The resolvers swarmlab's config uses; in every process that resolves it (the main process,
    and the launcher's workers through the import of `swarmlab.__main__`)."""
    from omegaconf import OmegaConf

    OmegaConf.register_new_resolver("swarmlab_groups", groups_help, replace=True)
    OmegaConf.register_new_resolver("swarmlab_dirname", job_dirname, replace=True)


def quiet(verbose: bool) -> None:
    """Keep third-party INFO lines off the terminal (verbose: leave logging as configured)."""
    if verbose:
        return
    os.environ.setdefault("MLFLOW_LOGGING_LEVEL", "WARNING")  # read when mlflow is first imported
    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "warning")  # read when distributed is first imported
    for name in NOISY:
        logging.getLogger(name).setLevel(logging.WARNING)
    for handler in logging.getLogger().handlers:  # Hydra's console handler; its file handler keeps INFO
        if isinstance(handler, logging.StreamHandler) and not isinstance(handler, logging.FileHandler):
            handler.setLevel(logging.WARNING)


class Quiet(Callback):
    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        quiet(bool(config.get("verbose", False)))

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        quiet(bool(config.get("verbose", False)))

    def on_job_start(self, config: DictConfig, **kwargs: Any) -> None:
        quiet(bool(config.get("verbose", False)))


def summary_table(job_dirs) -> str:
    """One line per job directory: name, best, held-out mean, epochs, stop reason, wall time."""
    from swarmlab.core.assembly import run_config
    from swarmlab.run.naming import run_name, run_overrides

    rows = []
    for d in job_dirs:
        d = Path(d)
        try:
            name = run_name(run_config(d), run_overrides(d))
        except Exception:
            name = d.name
        path = d / "summary.json"
        if not path.is_file():
            rows.append((d.name.split("_", 1)[0], name, "-", "-", "-", "-", "did not finish", "-"))
            continue
        s = json.loads(path.read_text())
        best = s.get("best") or {}
        test = best.get("test") or {}
        rows.append((d.name.split("_", 1)[0], name, _score(best.get("train")), _score(best.get("validation")),
                     _score(test.get("mean")), str(s["epochs"]), str(s["stop_reason"]), f"{s['wall_seconds']:.1f}"))
    head = ("job", "run", "train", "validation", "test", "epochs", "stop", "wall s")
    widths = [max(len(str(r[k])) for r in [head, *rows]) for k in range(len(head))]
    return "\n".join("  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip() for r in [head, *rows])


def _score(value) -> str:
    return f"{value:.4f}" if isinstance(value, (int, float)) else "-"


class SweepSummary(Callback):
    """Print the sweep's table once every job is done."""

    def __init__(self) -> None:
        self.sweep_dir: Path | None = None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        try:
            self.sweep_dir = Path(str(config.hydra.sweep.dir))
        except Exception:
            self.sweep_dir = None

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        if self.sweep_dir is None or not self.sweep_dir.is_dir():
            return
        jobs = sorted((p for p in self.sweep_dir.iterdir() if (p / ".hydra").is_dir()),
                      key=lambda p: int(p.name.split("_", 1)[0]) if p.name.split("_", 1)[0].isdigit() else 0)
        if jobs:
            print(f"sweep of {len(jobs)} runs -> {self.sweep_dir}\n{summary_table(jobs)}")
