"""MLflow against a real SQLite store in a temporary directory."""
import json
import os
import stat

import pytest

from conftest import SMOKE, run_cli

SMALL = [*SMOKE, "+reporter=mlflow", "epochs=3", "optimizer.popsize=6", "figures=true"]  # figures/ is an artifact


def client(tmp_path):
    from mlflow.tracking import MlflowClient

    return MlflowClient(f"sqlite:///{tmp_path / 'outputs' / 'mlflow.db'}")


def test_run_records_params_tags_metrics_artifacts(tmp_path):
    r = run_cli(SMALL + ["seed=2"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    c = client(tmp_path)
    exp = c.get_experiment_by_name("swarmlab")
    assert exp.artifact_location.startswith((tmp_path / "outputs" / "mlartifacts").as_uri())
    (run,) = c.search_runs(exp.experiment_id)
    assert run.info.status == "FINISHED"
    assert run.data.params["world.n_agents"] == "10" and run.data.params["optimizer.popsize"] == "6"
    assert run.data.tags["controller"] == "symbolic" and run.data.tags["optimizer"] == "cmaes"
    assert run.data.tags["seed"] == "2" and "mlflow.source.git.commit" in run.data.tags
    best = c.get_metric_history(run.info.run_id, "train/best")
    assert [m.step for m in best] == [1, 2, 3]
    for key in ("train/mean", "train/min", "train/max", "train/best_so_far", "epoch_seconds"):
        assert len(c.get_metric_history(run.info.run_id, key)) == 3
    arts = {a.path for a in c.list_artifacts(run.info.run_id)}
    assert {"history.jsonl", "best_genome.json", "summary.json", ".hydra", "figures"} <= arts
    local = json.loads(next(tmp_path.glob("outputs/runs/*/*/summary.json")).read_text())
    assert run.data.metrics["train/best_so_far"] == pytest.approx(local["best"]["train"])
    # the run's best under the name of its set, and what a sweeper would be given
    assert run.data.metrics["best/train"] == pytest.approx(local["best"]["train"]) and "best/validation" not in run.data.metrics
    assert run.data.metrics["objective"] == pytest.approx(local["objective"]["value"])
    assert run.data.tags["objective"] == "train" and run.data.tags["best.selected_on"] == "train"
    assert not any(k in run.data.metrics for k in ("best", "best_so_far", "raced", "raced_best"))


def test_joblib_multirun_on_fresh_store_records_parent_and_children(tmp_path):
    r = run_cli(["-m", "seed=0,1,2,3", "hydra/launcher=joblib", "hydra.launcher.n_jobs=4"] + SMALL,
                cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr
    c = client(tmp_path)
    runs = c.search_runs(c.get_experiment_by_name("swarmlab").experiment_id)
    parents = [x for x in runs if x.data.tags.get("sweep") == "parent"]
    children = [x for x in runs if "mlflow.parentRunId" in x.data.tags]
    assert len(parents) == 1 and len(children) == 4 and len(runs) == 5
    assert {x.data.tags["mlflow.parentRunId"] for x in children} == {parents[0].info.run_id}
    assert all(x.info.status == "FINISHED" for x in runs)
    assert sorted(x.data.tags["seed"] for x in children) == ["0", "1", "2", "3"]


def test_unreachable_tracking_uri_fails_before_compute(tmp_path):
    r = run_cli(SMALL + ["reporter.mlflow.tracking_uri=http://127.0.0.1:9"], cwd=tmp_path, timeout=120)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode != 0 and len(lines) == 1 and "reporter.mlflow.tracking_uri" in lines[0], r.stderr
    assert not list(tmp_path.rglob("history.jsonl")) and not list(tmp_path.rglob("summary.json"))


@pytest.mark.parametrize("how", ["file-in-the-way", "read-only"])
def test_unwritable_output_directory(tmp_path, how):
    if how == "read-only":
        if os.geteuid() == 0:
            pytest.skip("root writes through read-only permissions")
        blocked = tmp_path / "ro"
        blocked.mkdir()
        blocked.chmod(stat.S_IRUSR | stat.S_IXUSR)
    else:
        blocked = tmp_path / "file"
        blocked.write_text("keep me")
    r = run_cli(SMALL + ["~reporter.mlflow", f"hydra.run.dir={blocked / 'run'}"], cwd=tmp_path)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode != 0 and len(lines) == 1 and "hydra.run.dir" in lines[0], r.stderr
    assert not list(tmp_path.rglob("summary.json")) and not list(tmp_path.rglob("history.jsonl"))
    if how == "file-in-the-way":
        assert blocked.read_text() == "keep me"


def test_unwritable_store_one_line(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the store directory should be")
    r = run_cli(SMALL + [f"reporter.mlflow.tracking_uri=sqlite:///{blocker}/sub/mlflow.db"], cwd=tmp_path)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode != 0 and len(lines) == 1 and "reporter.mlflow.tracking_uri" in lines[0], r.stderr
    assert blocker.read_text().startswith("a file")


# Ctrl-C / SIGTERM: tests/test_rerun.py::test_interrupt_marks_killed_names_the_checkpoint_and_the_command_that_resumes


def test_the_artifact_schemes_are_mlflows():
    """The preflight's list of artifact-location schemes (read without importing MLflow) is MLflow's own."""
    from mlflow.store.artifact.artifact_repository_registry import _artifact_repository_registry

    from swarmlab.run.tracking import ARTIFACT_SCHEMES

    assert set(ARTIFACT_SCHEMES) == set(_artifact_repository_registry._registry) - {""}
