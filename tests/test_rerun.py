"""Running again in a used directory: finished -> refused, interrupted -> resumed, abandoned -> clean start;
interrupts end in one line; MLflow never holds a step twice."""
import json
import shlex
import signal
import subprocess
import sys
import time

import pytest

from conftest import SMOKE, run_cli
from swarmlab.run import checkpoints, rundir

TINY = [*SMOKE, "+reporter=mlflow", "optimizer.popsize=6", "seed=1"]  # MLflow: each step logged once
VOLATILE = {"sim_seconds", "opt_seconds", "epoch_seconds", "wall_seconds"}


def client(tmp_path):
    from mlflow.tracking import MlflowClient

    return MlflowClient(f"sqlite:///{tmp_path / 'outputs' / 'mlflow.db'}")


def runs_of(tmp_path, run_dir):
    c = client(tmp_path)
    exp = c.get_experiment_by_name("swarmlab")
    return c.search_runs(exp.experiment_id, filter_string=f"tags.run_dir = '{run_dir}'")


def epochs(run_dir):
    return [json.loads(line)["epoch"] for line in (run_dir / "history.jsonl").read_text().splitlines()]


def stable(run_dir):
    rows = [json.loads(x) for x in (run_dir / "history.jsonl").read_text().splitlines()]
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


def one_line(r):
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    return lines[0]


def test_finished_directory_is_refused_never_appended(tmp_path):
    d = tmp_path / "run"
    args = TINY + ["epochs=2", f"hydra.run.dir={d}"]
    assert run_cli(args, cwd=tmp_path).returncode == 0
    history, summary = (d / "history.jsonl").read_bytes(), (d / "summary.json").read_bytes()
    r = run_cli(args, cwd=tmp_path)
    assert r.returncode == 2 and "finished" in one_line(r) and str(d) in one_line(r)
    assert (d / "history.jsonl").read_bytes() == history and (d / "summary.json").read_bytes() == summary
    (run,) = runs_of(tmp_path, d)
    assert run.info.status == "FINISHED"


def test_history_without_checkpoint_starts_clean_and_marks_the_orphan(tmp_path):
    d = tmp_path / "run"
    assert run_cli(TINY + ["epochs=1", f"hydra.run.dir={tmp_path / 'first'}"], cwd=tmp_path).returncode == 0
    c = client(tmp_path)  # an earlier process in d died: history written, no checkpoint, its run RUNNING
    exp = c.get_experiment_by_name("swarmlab")
    orphan = c.create_run(exp.experiment_id, tags={"run_dir": str(d)}).info.run_id
    d.mkdir()
    old = '{"epoch": 1, "train/best": 0.9}\n{"epoch": 2, "train/best": 0.95}\n{"epoch": 3, "tr'
    (d / "history.jsonl").write_text(old)
    (d / "best_genome.json").write_text('{"old": true}')

    r = run_cli(TINY + ["epochs=2", f"hydra.run.dir={d}"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert epochs(d) == [1, 2]  # nothing mixed in
    (aside,) = (d / "abandoned").iterdir()
    assert (aside / "history.jsonl").read_text() == old and (aside / "best_genome.json").is_file()
    assert c.get_run(orphan).info.status == "FAILED"
    statuses = sorted(x.info.status for x in runs_of(tmp_path, d))
    assert statuses == ["FAILED", "FINISHED"]


def test_resume_repairs_history_and_logs_every_step_once(tmp_path):
    """The store may be ahead of the checkpoint (epochs logged after it, then a kill): those epochs
    are re-run but not logged again, and a partial last history line is dropped."""
    d = tmp_path / "run"
    base = TINY + ["checkpoint_every=1", f"hydra.run.dir={d}"]
    assert run_cli(base + ["epochs=2"], cwd=tmp_path).returncode == 0
    at_two = (d / "checkpoint.npz").read_bytes()
    (d / "summary.json").unlink()
    assert run_cli(base + ["epochs=4"], cwd=tmp_path).returncode == 0  # an interrupted run continues
    straight = stable(d)
    assert [r["epoch"] for r in straight] == [1, 2, 3, 4]

    # as if killed after logging epoch 4 with the checkpoint still at epoch 2, mid-way through a line
    (d / "summary.json").unlink()
    (d / "checkpoint.npz").write_bytes(at_two)
    with open(d / "history.jsonl", "a") as f:
        f.write('{"epoch": 5, "be')
    r = run_cli(base + ["epochs=4"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert stable(d) == straight  # re-run bit for bit, whole lines only
    (run,) = runs_of(tmp_path, d)
    c = client(tmp_path)
    for key in ("train/best", "train/best_so_far", "train/mean"):
        assert [m.step for m in sorted(c.get_metric_history(run.info.run_id, key), key=lambda m: m.step)] == [1, 2, 3, 4]
    assert run.info.status == "FINISHED"


def test_resume_with_other_settings_is_refused(tmp_path):
    d = tmp_path / "run"
    assert run_cli(TINY + ["epochs=2", "~reporter.mlflow", f"hydra.run.dir={d}"], cwd=tmp_path).returncode == 0
    (d / "summary.json").unlink()
    before = (d / "checkpoint.npz").read_bytes()
    r = run_cli(TINY + ["epochs=3", "~reporter.mlflow", "optimizer.popsize=8", f"hydra.run.dir={d}"], cwd=tmp_path)
    assert r.returncode == 2 and "optimizer.popsize" in one_line(r)
    assert (d / "checkpoint.npz").read_bytes() == before and epochs(d) == [1, 2]


def test_a_directory_in_use_is_refused(tmp_path):
    d = tmp_path / "run"
    d.mkdir()
    with rundir.DirLock(d):
        r = run_cli(TINY + ["epochs=1", "~reporter.mlflow", f"hydra.run.dir={d}"], cwd=tmp_path)
    assert r.returncode == 2 and "in use" in one_line(r)
    assert not (d / "history.jsonl").exists()


def test_failed_resume_leaves_the_directory_as_it_was(tmp_path):
    d = tmp_path / "run"
    d.mkdir()
    (d / "checkpoint.npz").write_bytes(checkpoints.dumps({"epoch": 2, "optimizer": {"es": b"garbage"}}))
    (d / "history.jsonl").write_text('{"epoch": 1}\n{"epoch": 2}\n')
    before = sorted(p.name for p in d.iterdir())
    r = run_cli([f"resume={d}", "epochs=3", "~reporter.mlflow", "progress=false"], cwd=tmp_path)
    assert r.returncode == 2 and "checkpoint" in one_line(r)
    assert sorted(p.name for p in d.iterdir() if p.name != rundir.LOCK) == before  # no outcmaes/, no figures/


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupt_marks_killed_names_the_checkpoint_and_the_command_that_resumes(tmp_path, sig):
    d = tmp_path / "run"
    args = TINY + ["epochs=100000", "checkpoint_every=1", "spawns.train=0..2", f"hydra.run.dir={d}"]
    proc = subprocess.Popen([sys.executable, "-m", "swarmlab", *args], cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if (d / "checkpoint.npz").exists() and (d / "history.jsonl").exists() and len(epochs(d)) >= 3:
            break
        time.sleep(0.02)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + sig, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    ckpt = checkpoints.load(d / "checkpoint.npz")["epoch"]
    assert f"interrupted by {signal.Signals(sig).name}" in lines[0]
    assert f"the checkpoint holds epoch {ckpt}" in lines[0] and "resume with: " in lines[0]
    assert not (d / "summary.json").exists()
    (run,) = runs_of(tmp_path, d)
    assert run.info.status == "KILLED"
    if sig != signal.SIGINT:
        return
    # the printed command continues the run (capped here at a few more epochs)
    command = shlex.split(lines[0].split("resume with: ", 1)[1])
    assert command[:3] == ["python", "-m", "swarmlab"] and f"hydra.run.dir={d}" in command
    stop = ckpt + 2
    r = subprocess.run([sys.executable, *command[1:], f"epochs={stop}"], cwd=tmp_path, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert epochs(d) == list(range(1, stop + 1))
    c = client(tmp_path)
    (run,) = runs_of(tmp_path, d)
    assert run.info.status == "FINISHED"
    steps = sorted(m.step for m in c.get_metric_history(run.info.run_id, "train/best"))
    assert steps == list(range(1, stop + 1))
