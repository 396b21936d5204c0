"""End to end: a tracked sweep, its summary table, a quiet terminal, the report logged to
the sweep's parent run, test scores and evaluations in the runs' MLflow runs."""
import json

import pytest

from conftest import SMOKE, run_cli

SMALL = [*SMOKE, "+reporter=mlflow", "epochs=3", "optimizer.popsize=6", "figures=true", "spawns.test=1..4"]


def client(tmp_path):
    from mlflow.tracking import MlflowClient

    return MlflowClient(f"sqlite:///{tmp_path / 'outputs' / 'mlflow.db'}")


@pytest.mark.slow
def test_sweep_report_and_evaluate_in_mlflow(tmp_path):
    r = run_cli(["-m", "seed=0,1", *SMALL], cwd=tmp_path, timeout=900)
    assert r.returncode == 0, r.stderr
    out = r.stdout + r.stderr
    assert " INFO " not in out and "Creating initial MLflow database" not in out  # quiet by default
    table = out[out.index("sweep of 2 runs"):].splitlines()
    assert table[1].split()[:5] == ["job", "run", "train", "validation", "test"] and len(table) == 4
    assert table[2].split()[1].startswith("smoke/symbolic-cmaes/s0/")  # the preset names the runs
    assert table[3].split()[1].startswith("smoke/symbolic-cmaes/s1/")

    c = client(tmp_path)
    runs = c.search_runs([c.get_experiment_by_name("swarmlab").experiment_id])
    (parent,) = [x for x in runs if x.data.tags.get("sweep") == "parent"]
    children = [x for x in runs if "mlflow.parentRunId" in x.data.tags]
    assert len({x.info.run_name for x in children}) == 2  # names say which seed
    for child in children:
        assert 0 <= child.data.metrics["test/mean"] <= 1
        assert "test.json" in {a.path for a in c.list_artifacts(child.info.run_id)}

    r = run_cli([f"parent={parent.info.run_id}", "out=outputs/report"], cwd=tmp_path, module="swarmlab.tools.report",
                timeout=600)
    assert r.returncode == 0, r.stderr
    assert "| smoke/symbolic-cmaes | 2 |" in r.stdout
    logged = {a.path for a in c.list_artifacts(parent.info.run_id, "report")}
    assert {"report/best_fitness.png", "report/test.png", "report/comparison.md", "report/comparison.csv"} <= logged

    run_dir = next(tmp_path.glob("outputs/sweeps/*/*/0_*"))
    r = run_cli([f"genome={run_dir / 'best_genome.json'}", "spawns=1..3"], cwd=tmp_path, module="swarmlab.tools.evaluate")
    assert r.returncode == 0, r.stderr
    ev = json.loads((run_dir / "evaluation_best_genome_custom_1-3.json").read_text())
    assert ev["seeds"] == [1, 2, 3] and ev["set"] == "custom"
    (child,) = [x for x in children if x.data.tags["run_dir"] == str(run_dir.resolve())]
    assert c.get_run(child.info.run_id).data.metrics["eval/custom/best_genome/mean"] == pytest.approx(ev["mean"])


@pytest.mark.slow
def test_verbose_lets_library_lines_through(tmp_path):
    r = run_cli([*SMALL, "spawns.test=[]", "verbose=true"], cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "Creating initial MLflow database" in r.stdout + r.stderr
