"""Every tool on a bad input: exit 2, one stderr line naming the file or key, no traceback, nothing
written (the case's folder is listed before and after). Real processes, as a user runs them."""
from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import SMOKE, run_cli

TINY = [*SMOKE, "optimizer.popsize=6", "seed=1", "epochs=2"]


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("made")
    d = base / "run"
    r = run_cli([*TINY, f"hydra.run.dir={d}"], cwd=base)
    assert r.returncode == 0, r.stderr
    (d / "test.json").write_text('{"seeds": [1, 2, 3], "scores": [0.1, 0.2, 0.3], "mean": 0.2, "std": 0.1}\n')
    return d


def _listing(d: Path) -> list[tuple[str, int, int]]:
    return sorted((str(p.relative_to(d)), p.lstat().st_size, p.lstat().st_mode) for p in d.rglob("*"))


def _edit_config(run: Path, drop: str) -> None:
    import yaml

    path = run / ".hydra" / "config.yaml"
    cfg = yaml.safe_load(path.read_text())
    cfg.pop(drop)
    path.write_text(yaml.safe_dump(cfg))


# name: (how the copy of the run is damaged, tools and their arguments, a word the line must hold)
CASES = {
    "summary_not_json": (lambda r, w: (r / "summary.json").write_text('{"best_fit'), "summary.json"),
    "summary_a_list": (lambda r, w: (r / "summary.json").write_text("[1, 2]"), "summary.json"),
    "summary_a_folder": (lambda r, w: ((r / "summary.json").unlink(), (r / "summary.json").mkdir()), "summary.json"),
    "summary_nan": (lambda r, w: (r / "summary.json").write_text('{"best": {"train": NaN}}'), "best.train"),
    "heldout_not_json": (lambda r, w: (r / "test.json").write_text('{"scores": [1,'), "test.json"),
    "heldout_scores_text": (lambda r, w: (r / "test.json").write_text('{"scores": "abc"}'), "scores"),
    "heldout_a_list": (lambda r, w: (r / "test.json").write_text("[1]"), "test.json"),
    "heldout_seeds_short": (lambda r, w: (r / "test.json").write_text('{"seeds": [1], "scores": [1, 2]}'),
                            "seeds"),
    "config_without_seed": (lambda r, w: _edit_config(r, "seed"), "seed"),
    "config_without_fitness": (lambda r, w: _edit_config(r, "fitness"), "fitness"),
    "config_not_yaml": (lambda r, w: (r / ".hydra" / "config.yaml").write_text(": : :"), "config.yaml"),
}


def _prepare(finished: Path, tmp_path: Path, damage) -> Path:
    run = tmp_path / "run"
    shutil.copytree(finished, run)
    damage(run, tmp_path)
    return run


def _refused(args, cwd: Path, tool: str, word: str) -> None:
    before = _listing(cwd)
    r = run_cli(args, cwd=cwd, module=f"swarmlab.tools.{tool}", timeout=300)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert word in lines[0], lines[0]
    assert _listing(cwd) == before


@pytest.mark.parametrize("tool", ["report", "plots"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_a_damaged_run_directory_is_refused_in_one_line(finished, tmp_path, case, tool):
    damage, word = CASES[case]
    run = _prepare(finished, tmp_path, damage)
    args = [str(run), f"out={tmp_path / 'out'}", "test=", "mlflow=false"] if tool == "report" else [str(run)]
    _refused(args, tmp_path, tool, word)


def test_plots_refuse_a_file_where_figures_go(finished, tmp_path):
    run = _prepare(finished, tmp_path, lambda r, w: (shutil.rmtree(r / "figures", ignore_errors=True),
                                                     (r / "figures").write_text("x")))
    _refused([str(run)], tmp_path, "plots", "figures")


def test_report_refuses_an_out_under_a_file(finished, tmp_path):
    run = _prepare(finished, tmp_path, lambda r, w: (w / "afile").write_text("x"))
    _refused([str(run), f"out={tmp_path / 'afile' / 'sub'}", "test=", "mlflow=false"], tmp_path, "report",
             "afile")


@pytest.mark.parametrize("tool, args, word", [
    ("animate", ["width=100000000"], "width"),
    ("animate", ["spawn=99999999999999999999999"], "spawn"),
    ("animate", ["fps=100000"], "fps"),
    ("animate", ["ticks=" + "9" * 400], "ticks"),
    ("viewer", ["spawn=99999999999999999999999"], "spawn"),
    ("evaluate", ["spawns=0..10000000000"], "spawns"),
    ("evaluate", ["spawns=9223372036854775807..9223372036854775808"], "spawns"),
])
def test_huge_counts_are_refused_up_front(finished, tmp_path, tool, args, word):
    run = _prepare(finished, tmp_path, lambda r, w: None)
    _refused([f"genome={run / 'best_genome.json'}", *args], tmp_path, tool, word)


def test_report_refuses_a_huge_test_set(finished, tmp_path):
    run = _prepare(finished, tmp_path, lambda r, w: None)
    _refused([str(run), "test=0..10000000000", "mlflow=false"], tmp_path, "report", "test")


@pytest.mark.parametrize("kind", ["fifo", "device"])
@pytest.mark.parametrize("tool", ["evaluate", "animate"])
def test_an_output_that_is_a_special_file_is_refused_and_kept(finished, tmp_path, kind, tool):
    run = _prepare(finished, tmp_path, lambda r, w: None)
    if kind == "fifo":
        target = tmp_path / ("out.mp4" if tool == "animate" else "out.json")
        os.mkfifo(target)
    else:
        target = Path(os.devnull)
        if tool == "animate":
            pytest.skip("animate refuses a name without .mp4 / .gif before it looks at the file")
    key = "output" if tool == "evaluate" else "out"
    _refused([f"genome={run / 'best_genome.json'}", "spawns=1..2" if tool == "evaluate" else "ticks=2",
              f"{key}={target}"], tmp_path, tool, key)
    mode = target.lstat().st_mode
    assert (stat.S_ISFIFO(mode) if kind == "fifo" else stat.S_ISCHR(mode))  # still what it was


def test_every_file_a_tracked_run_makes_follows_the_umask(tmp_path):
    d = tmp_path / "run"
    code = ("import os, sys, runpy; os.umask(0o077); sys.argv = ['swarmlab', *sys.argv[1:]]; "
            "runpy.run_module('swarmlab', run_name='__main__')")
    r = subprocess.run([sys.executable, "-c", code, *TINY, "+reporter=mlflow", f"hydra.run.dir={d}"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    made = [p for p in tmp_path.rglob("*") if not p.is_symlink()]
    assert any(p.name == "mlflow.db.lock" for p in made)
    loose = [(str(p), oct(p.stat().st_mode & 0o777)) for p in made if p.stat().st_mode & 0o077]
    assert not loose, loose
