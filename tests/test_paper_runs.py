"""Paper-setting end-to-end runs (slow: minutes). They run in CI with the default command."""
import json

import pytest

from conftest import run_cli


@pytest.mark.slow
def test_full_cmaes_run_mills_and_generalises(tmp_path):
    r = run_cli(["epochs=300", "progress=false"], cwd=tmp_path, timeout=900)
    assert r.returncode == 0, r.stderr
    run = next(tmp_path.glob("outputs/runs/*/*/summary.json")).parent
    summary = json.loads((run / "summary.json").read_text())
    assert summary["best"]["train"] >= 0.97, summary
    r = run_cli([f"genome={run / 'best_genome.json'}", "spawns=test"], cwd=tmp_path, module="swarmlab.tools.evaluate")
    assert r.returncode == 0, r.stderr
    ev = json.loads((run / "evaluation_best_genome_test_1-100.json").read_text())
    assert ev["set"] == "test" and ev["seeds"] == list(range(1, 101)) and len(ev["scores"]) == 100
    assert ev["median"] >= 0.95, ev["median"]
    # the run scored the same controller on the same 100 test spawns itself
    assert summary["best"]["test"]["mean"] == pytest.approx(ev["mean"])
