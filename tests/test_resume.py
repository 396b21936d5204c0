"""Kill a run with SIGKILL after a checkpoint, resume it, get the uninterrupted result to the bit."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import run_cli

PIPELINES = {
    "symbolic-cmaes": ["spawns.train=0..3", "spawns.test=4..103", "epochs=14", "optimizer.sigma0=0.3"],
    "snn-eons": ["experiment=paper_snn", "optimizer.population_size=24", "epochs=14", "world.ticks=600",
                 "fitness.window=300"],
}
VOLATILE = {"sim_seconds", "opt_seconds", "epoch_seconds", "wall_seconds"}


def history(run_dir):
    rows = [json.loads(x) for x in (run_dir / "history.jsonl").read_text().splitlines()]
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


def start(args, cwd):
    return subprocess.Popen([sys.executable, "-m", "swarmlab", *args], cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize("pipeline", sorted(PIPELINES))
def test_sigkill_then_resume_is_bit_identical(tmp_path, pipeline):
    common = PIPELINES[pipeline] + ["checkpoint_every=1", "progress=false", "seed=3"]
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    r = run_cli(common + [f"hydra.run.dir={straight}"], cwd=tmp_path,
                timeout=600)
    assert r.returncode == 0, r.stderr

    args = common + [f"hydra.run.dir={killed}"]
    proc = start(args, tmp_path)
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        h = killed / "history.jsonl"
        if (killed / "checkpoint.npz").exists() and h.exists() and len(h.read_text().splitlines()) >= 4:
            os.kill(proc.pid, signal.SIGKILL)
            break
        time.sleep(0.01)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the run ended before it could be killed"
    assert not (killed / "summary.json").exists()

    r = run_cli(args, cwd=tmp_path, timeout=600)  # the same command in the same directory continues
    assert r.returncode == 0, r.stderr
    assert history(killed) == history(straight)
    assert (killed / "best_genome.json").read_text() == (straight / "best_genome.json").read_text()
    a = json.loads((killed / "summary.json").read_text())
    b = json.loads((straight / "summary.json").read_text())
    assert (a["best"], a["epochs"], a["stop_reason"]) == (b["best"], b["epochs"], b["stop_reason"])

    # MLflow: one run, continued
    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{tmp_path / 'outputs' / 'mlflow.db'}")
    exp = client.get_experiment_by_name("swarmlab")
    runs = client.search_runs(exp.experiment_id, filter_string=f"tags.run_dir = '{killed}'")
    assert len(runs) == 1 and runs[0].info.status == "FINISHED"
    # exactly one point per epoch: the epochs re-run after the checkpoint are not logged again
    for key in ("train/best", "train/mean", "train/best_so_far"):
        steps = sorted(m.step for m in client.get_metric_history(runs[0].info.run_id, key))
        assert steps == list(range(1, a["epochs"] + 1)), key


def test_corrupt_checkpoint_one_line_and_untouched(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "checkpoint.npz").write_bytes(b"not a checkpoint")
    (run / "history.jsonl").write_text('{"epoch": 1}\n')
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    r = run_cli([f"resume={run}", "epochs=2", "~reporter.mlflow"], cwd=tmp_path)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode != 0 and len(lines) == 1 and "checkpoint" in lines[0], r.stderr
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.name in before} == before
    assert not (run / "summary.json").exists() and not (run / "outcmaes").exists()
