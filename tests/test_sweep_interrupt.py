"""Ctrl-C to a joblib sweep's process group: one line on stderr, no MLflow run left RUNNING, every
job's checkpoint kept. A real sweep in real processes, SIGINT to the whole group as a terminal
sends it."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from conftest import SMOKE

JOBS = 2


def _store(tmp_path):
    from mlflow.tracking import MlflowClient

    c = MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}")
    exp = c.get_experiment_by_name("swarmlab")
    return c, c.search_runs([exp.experiment_id])


def test_ctrl_c_to_a_joblib_sweep_is_one_line_and_leaves_no_run_running(tmp_path):
    sweep = tmp_path / "sweep"
    args = [sys.executable, "-m", "swarmlab", "-m", *SMOKE, f"seed=1,{JOBS}", "hydra/launcher=joblib",
            f"hydra.launcher.n_jobs={JOBS}", "+reporter=mlflow",
            f"reporter.mlflow.tracking_uri=sqlite:///{tmp_path / 'mlflow.db'}",
            f"reporter.mlflow.artifact_location={tmp_path / 'artifacts'}", "epochs=400", "checkpoint_every=1",
            "optimizer.popsize=6", "spawns.train=0..3", f"hydra.sweep.dir={sweep}"]
    proc = subprocess.Popen(args, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # its own process group, as a terminal's foreground job
    deadline = time.time() + 400
    while time.time() < deadline and proc.poll() is None:
        if len(list(sweep.glob("*/checkpoint.npz"))) == JOBS:  # every job is under way
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.stderr.read()
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=300)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert proc.returncode == 130, err
    assert len(lines) == 1 and "Traceback" not in err and "interrupted" in lines[0], err
    _, runs = _store(tmp_path)
    assert runs and not [r.info.run_id for r in runs if r.info.status == "RUNNING"]
    assert {r.info.status for r in runs} <= {"KILLED", "FINISHED"}
    assert len(list(sweep.glob("*/checkpoint.npz"))) == JOBS
