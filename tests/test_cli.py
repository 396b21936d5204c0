"""The command line, end to end, as a user runs it."""
import json
from pathlib import Path

import pytest

from conftest import SMOKE, run_cli


def _run_dir(base: Path) -> Path:
    dirs = [p.parent for p in base.glob("outputs/runs/*/*/.hydra")]
    assert len(dirs) == 1, dirs
    return dirs[0]


def test_main_job_smoke_and_evaluate(tmp_path):
    r = run_cli(["epochs=3", "optimizer.popsize=8", "world.ticks=200", "fitness.window=100", "~reporter.mlflow"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    run = _run_dir(tmp_path)
    summary = json.loads((run / "summary.json").read_text())
    for key in ("best", "best_genome", "objective", "epochs", "stop_reason", "wall_seconds"):
        assert key in summary
    best = summary["best"]
    assert summary["epochs"] == 3 and 0 <= best["train"] <= 1
    assert best["selected_on"] == "train" and best["validation"] is None  # no validation set
    assert summary["objective"] == {"name": "train", "value": best["train"]}
    history = [json.loads(line) for line in (run / "history.jsonl").read_text().splitlines()]
    assert [h["epoch"] for h in history] == [1, 2, 3]
    assert len(history[0]["train/fitness"]) == 8
    assert max(h["train/best"] for h in history) == pytest.approx(best["train"])
    assert (run / "outcmaes").is_dir() and not (tmp_path / "outcmaes").exists()
    assert (run / ".hydra" / "config.yaml").is_file()
    assert (run / "figures" / "fitness.png").is_file() and (run / "figures" / "episode.png").is_file()

    out = tmp_path / "eval.json"
    r = run_cli([f"genome={run / 'best_genome.json'}", "spawns=1..5", f"output={out}"], cwd=tmp_path,
                module="swarmlab.tools.evaluate")
    assert r.returncode == 0, r.stderr
    ev = json.loads(out.read_text())
    assert ev["set"] == "custom" and ev["seeds"] == [1, 2, 3, 4, 5] and len(ev["scores"]) == 5
    assert ev["mean"] == pytest.approx(sum(ev["scores"]) / 5)


def test_same_seed_same_run(tmp_path):
    args = [*SMOKE, "epochs=2", "optimizer.popsize=6", "seed=0"]
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    assert run_cli(args, cwd=a).returncode == 0
    assert run_cli(args, cwd=b).returncode == 0
    ha = [json.loads(x)["train/fitness"] for x in (_run_dir(a) / "history.jsonl").read_text().splitlines()]
    hb = [json.loads(x)["train/fitness"] for x in (_run_dir(b) / "history.jsonl").read_text().splitlines()]
    assert ha == hb


@pytest.mark.parametrize("args,needle", [
    (["controller=nope"], "controller=nope: unknown controller; available:"),
    (["world.n_agents=-4"], "world.n_agents: expected an integer >= 2"),
    (["sensor.fov=7"], "sensor.fov: expected an angle in (0, 2 pi]"),
    (["sensor.fov=0"], "sensor.fov"),
    (["sensor.fovv=1"], "sensor.fovv"),
    (["optimizer=eons"], "optimizer=eons: evolves network genomes, but controller=symbolic takes vector genomes"),
    (["controller=snn"], "optimizer=cmaes: evolves vector genomes, but controller=snn takes network genomes"),
    (["-m", "seed=interval(0,4)"], "interval sweeps need a sweeper"),
])
def test_bad_input_one_line_nonzero_no_summary(tmp_path, args, needle):
    r = run_cli(args, cwd=tmp_path)
    assert r.returncode != 0
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0], r.stderr
    assert not list(tmp_path.rglob("summary.json"))


def test_missing_genome_file(tmp_path):
    r = run_cli([f"genome={tmp_path / 'nope.json'}"], cwd=tmp_path, module="swarmlab.tools.evaluate")
    assert r.returncode != 0
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "nope.json" in lines[0] and "not found" in lines[0]
    assert not list(tmp_path.rglob("*.json"))


def test_plugin_fitness_runs_in_the_compiled_path(tmp_path):
    import shutil

    from conftest import ROOT

    (tmp_path / "plugins").mkdir()
    shutil.copy(ROOT / "plugins" / "dispersion.py", tmp_path / "plugins" / "dispersion.py")
    r = run_cli([*SMOKE, "fitness=dispersion", "fitness.target=0.4", "epochs=2", "optimizer.popsize=6"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    summary = json.loads(next(tmp_path.glob("outputs/runs/*/*/summary.json")).read_text())
    assert summary["components"]["fitness"] == "dispersion" and 0 < summary["best"]["train"] <= 1
    r = run_cli(["fitness=nope"], cwd=tmp_path)
    assert "dispersion" in r.stderr and r.returncode != 0


def test_resume_alone_replays_the_runs_own_overrides(tmp_path):
    """`resume=DIR` with no other overrides continues DIR's run in DIR, with DIR's settings."""
    args = [*SMOKE, "optimizer.popsize=5", "seed=4", "checkpoint_every=1"]
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    assert run_cli([*args, "epochs=3"], cwd=a).returncode == 0
    run = _run_dir(a)
    (run / "summary.json").unlink()  # as if stopped after its epoch-3 checkpoint, before finishing
    r = run_cli([f"resume={run}", "epochs=5"], cwd=a)
    assert r.returncode == 0, r.stderr
    assert _run_dir(a) == run  # no second run directory
    assert run_cli([*args, "epochs=5"], cwd=b).returncode == 0  # the same run, uninterrupted
    ha = [json.loads(x)["train/fitness"] for x in (run / "history.jsonl").read_text().splitlines()]
    hb = [json.loads(x)["train/fitness"] for x in (_run_dir(b) / "history.jsonl").read_text().splitlines()]
    assert len(ha) == 5 and ha == hb


def test_shell_completion_as_hydra_documents_it(tmp_path):
    r = run_cli(["-sc", "install=bash"], cwd=tmp_path)
    assert r.returncode == 0 and "hydra_bash_completion" in r.stdout, r.stderr
    assert not (tmp_path / "outputs").exists()
