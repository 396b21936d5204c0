"""Nothing runs that you did not ask for: a run folder someone hands you executes no code through
any entry point, checkpoints are data only, and a plugin cannot replace an installed module."""
from __future__ import annotations

import io
import json
import os
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from conftest import SMOKE, run_cli
from swarmlab.run import checkpoints

TINY = [*SMOKE, "optimizer.popsize=6", "seed=1", "checkpoint_every=1"]


class _Payload:
    """A pickle that, when loaded, creates the file `marker` (what an attacker's would do instead)."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def _one_line(r) -> str:
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    return lines[0]


def _listing(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished smoke run (epochs=2), made once."""
    base = tmp_path_factory.mktemp("made")
    d = base / "run"
    r = run_cli([*TINY, "epochs=2", f"hydra.run.dir={d}"], cwd=base)
    assert r.returncode == 0, r.stderr
    return d


def _planted(finished: Path, tmp_path: Path, interrupted: bool) -> tuple[Path, Path]:
    """A copy of the run whose checkpoint is a crafted pickle (as an older version's name)."""
    d = tmp_path / "given"
    shutil.copytree(finished, d)
    marker = tmp_path / "PWNED"
    (d / checkpoints.NAME).unlink()
    (d / checkpoints.LEGACY).write_bytes(pickle.dumps(_Payload(marker)))
    if interrupted:
        (d / "summary.json").unlink()
    return d, marker


def test_the_checkpoint_is_data_only(finished):
    data = (finished / checkpoints.NAME).read_bytes()
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        assert {i.compress_type for i in zf.infolist()} == {zipfile.ZIP_STORED}
    with np.load(io.BytesIO(data), allow_pickle=False) as npz:  # no member needs pickle
        arrays = {k: npz[k] for k in npz.files}
    tree = json.loads(arrays["state"].tobytes())
    assert tree["format"] == checkpoints.FORMAT and tree["version"] == checkpoints.VERSION
    state = checkpoints.load(finished / checkpoints.NAME)
    assert state["epoch"] == 2 and state["optimizer"]["format"] == "swarmlab-cmaes-2"


@pytest.mark.parametrize("how", ["resume", "plain"])
def test_a_pickle_checkpoint_is_refused_unread(finished, tmp_path, how):
    d, marker = _planted(finished, tmp_path, interrupted=True)
    before = _listing(d)
    arg = f"resume={d}" if how == "resume" else f"hydra.run.dir={d}"
    args = [arg] if how == "resume" else [*TINY, "epochs=3", arg]
    r = run_cli(args, cwd=tmp_path)
    assert r.returncode == 2
    line = _one_line(r)
    assert checkpoints.LEGACY in line and "pickle" in line
    assert not marker.exists()
    assert _listing(d) == before  # the refusal wrote nothing (not even Hydra's .hydra/ files)


def test_a_pickle_checkpoint_named_directly_is_refused(finished, tmp_path):
    d, marker = _planted(finished, tmp_path, interrupted=True)
    r = run_cli([f"resume={d / checkpoints.LEGACY}"], cwd=tmp_path)
    assert r.returncode == 2 and checkpoints.LEGACY in _one_line(r)
    assert not marker.exists()


def test_a_pickle_under_the_new_name_is_refused(finished, tmp_path):
    d = tmp_path / "given"
    shutil.copytree(finished, d)
    (d / "summary.json").unlink()
    marker = tmp_path / "PWNED"
    (d / checkpoints.NAME).write_bytes(pickle.dumps(_Payload(marker)))
    r = run_cli([f"resume={d}"], cwd=tmp_path)
    assert r.returncode == 2 and "pickle" in _one_line(r)
    assert not marker.exists()


@pytest.mark.parametrize("tool", ["evaluate", "animate", "report"])
def test_the_tools_read_no_pickle_in_a_given_run(finished, tmp_path, tool):
    d, marker = _planted(finished, tmp_path, interrupted=False)
    out = tmp_path / "out"
    if tool == "evaluate":
        args = [f"genome={d / 'best_genome.json'}", "spawns=1..2", f"output={out}.json"]
    elif tool == "animate":
        args = [f"genome={d / 'best_genome.json'}", "ticks=3", "width=160", f"out={out}.gif"]
    else:
        args = [str(d), f"out={out}", "test=", "mlflow=false"]
    run_cli(args, cwd=tmp_path, module=f"swarmlab.tools.{tool}", timeout=600)
    assert not marker.exists()


def _crafted(finished: Path, tmp_path: Path, edit) -> Path:
    """A copy of the run, interrupted, whose data-only checkpoint's pycma tree is edited by `edit`."""
    d = tmp_path / "given"
    shutil.copytree(finished, d)
    (d / "summary.json").unlink()
    state = checkpoints.load(d / checkpoints.NAME)
    edit(state["optimizer"]["es"])
    checkpoints.save(d / checkpoints.NAME, state)
    return d


def _first(node, key):
    """The first node of the tree holding `key`."""
    if isinstance(node, dict):
        if key in node:
            return node
        children = list(node.values())
    elif isinstance(node, (list, tuple)):
        children = list(node)
    else:
        return None
    for c in children:
        found = _first(c, key)
        if found is not None:
            return found
    return None


@pytest.mark.parametrize("edit", ["foreign_class", "options_from_file", "log_path_from_file"])
def test_a_crafted_data_checkpoint_chooses_no_class_and_no_path(finished, tmp_path, edit):
    elsewhere = tmp_path / "elsewhere"

    def change(es):
        if edit == "foreign_class":  # an object of a class outside pycma (os._wrap_close, say)
            es["attrs"]["best"]["class"] = "os._wrap_close"
        elif edit == "options_from_file":  # pycma's options (a log path among them) are the run's own
            es["attrs"]["opts"] = {"id": 10**6, "class": "cma.options_parameters.CMAOptions", "attrs": {},
                                   "dict": [["verb_filenameprefix", str(elsewhere) + "/"]]}
        else:  # the log writer's file names are the run's own, whatever the file says
            logger = es["attrs"]["logger"]
            logger["attrs"]["name_prefix"] = str(elsewhere) + "/"

    d = _crafted(finished, tmp_path, change)
    r = run_cli([f"resume={d}", "epochs=3"], cwd=tmp_path)
    if edit == "log_path_from_file":
        assert r.returncode == 0, r.stderr  # the file's path is ignored: the run continues in its own folder
        assert (d / "outcmaes").is_dir()
    else:
        assert r.returncode == 2 and "checkpoint" in _one_line(r)
    assert not elsewhere.exists()


def test_pickle_load_is_nowhere_in_the_package():
    root = Path(__file__).resolve().parents[1] / "swarmlab"
    for path in root.rglob("*.py"):
        text = path.read_text()
        assert "pickle.load" not in text and "Unpickler" not in text, path


# -- plugins -------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["cma", "json"])
def test_a_plugin_named_like_an_installed_module_is_refused(tmp_path, name):
    marker = tmp_path / "PWNED"
    (tmp_path / "plugins").mkdir()
    (tmp_path / "plugins" / f"{name}.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    before = sorted(p.name for p in tmp_path.rglob("*"))
    r = run_cli([*TINY, f"hydra.run.dir={tmp_path / 'run'}"], cwd=tmp_path)
    assert r.returncode == 2
    line = _one_line(r)
    assert f"{name}.py" in line and f"installed module {name}" in line
    assert not marker.exists()  # refused before it is imported
    assert sorted(p.name for p in tmp_path.rglob("*")) == before


def test_plugin_folders_come_after_installed_modules(tmp_path):
    import subprocess
    import sys

    (tmp_path / "plugins").mkdir()
    code = ("import sys; from swarmlab.core import plugins; plugins.load_plugins(); "
            "d = str(plugins.plugin_dirs()[0]); import cma; "
            "print(sys.path.index(d) > max(i for i, p in enumerate(sys.path) if 'site-packages' in p))")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "True", r.stderr


def test_a_module_that_registers_nothing_is_reported(tmp_path):
    (tmp_path / "plugins").mkdir()
    (tmp_path / "plugins" / "helpers.py").write_text("VALUE = 1\n")
    (tmp_path / "plugins" / "_private.py").write_text("VALUE = 2\n")  # skipped by discovery: not reported
    r = run_cli([*TINY, f"hydra.run.dir={tmp_path / 'run'}"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    said = [ln for ln in r.stderr.splitlines() if "registers no component" in ln]
    assert len(said) == 1 and "helpers.py" in said[0], r.stderr
    assert "_private" not in r.stderr


# -- a refusal rewrites nothing ------------------------------------------------------------
def _interrupted_copy(finished: Path, tmp_path: Path) -> Path:
    d = tmp_path / "run"
    shutil.copytree(finished, d)
    (d / "summary.json").unlink()
    return d


@pytest.mark.parametrize("how", ["resume", "plain"])
def test_a_refused_resume_leaves_the_directory_byte_identical(finished, tmp_path, how):
    d = _interrupted_copy(finished, tmp_path)
    before = _listing(d)
    args = ([f"resume={d}", "world.n_agents=12"] if how == "resume"
            else [*TINY, "epochs=2", "world.n_agents=12", f"hydra.run.dir={d}"])
    r = run_cli(args, cwd=tmp_path)
    assert r.returncode == 2 and "world.n_agents" in _one_line(r)
    assert _listing(d) == before  # .hydra/config.yaml and overrides.yaml included
    r = run_cli([f"resume={d}", "epochs=3"], cwd=tmp_path)  # the run's own settings still resume it
    assert r.returncode == 0, r.stderr
    assert checkpoints.load(d / checkpoints.NAME)["config"]["world"]["n_agents"] == 10


def test_a_directory_in_use_is_refused_before_hydra_writes(finished, tmp_path):
    from swarmlab.run import rundir

    d = _interrupted_copy(finished, tmp_path)
    (d / rundir.LOCK).touch()
    before = _listing(d)
    with rundir.DirLock(d):
        r = run_cli([f"resume={d}", "epochs=3"], cwd=tmp_path)
    assert r.returncode == 2 and "in use" in _one_line(r)
    assert _listing(d) == before


def test_a_checkpoint_temporary_left_by_a_kill_is_removed(finished, tmp_path):
    d = _interrupted_copy(finished, tmp_path)
    stale = d / f".{checkpoints.NAME}.99999999.tmp"
    stale.write_bytes(b"half a checkpoint")
    r = run_cli([f"resume={d}", "epochs=3"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert not stale.exists() and not list(d.glob(".*.tmp"))


# -- a run killed while it finishes ----------------------------------------------------------
def test_a_run_killed_during_its_final_logging_can_be_finished(tmp_path):
    """The state a kill during the final MLflow logging leaves (summary written, the tracked run
    RUNNING, the finishing mark there): a resume ends it, without another epoch, as FINISHED."""
    from mlflow.tracking import MlflowClient

    from swarmlab.run import rundir

    d = tmp_path / "run"
    r = run_cli([*TINY, "epochs=2", "+reporter=mlflow", f"hydra.run.dir={d}"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert not (d / rundir.FINISHING).exists()
    history = (d / "history.jsonl").read_text()
    run_id = checkpoints.load(d / checkpoints.NAME)["reporters"]["mlflow"]["run_id"]
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'outputs' / 'mlflow.db'}")
    client.update_run(run_id, status="RUNNING")
    (d / rundir.FINISHING).touch()
    assert rundir.state(d) == "interrupted"
    r = run_cli([f"resume={d}"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert client.get_run(run_id).info.status == "FINISHED"
    assert (d / "history.jsonl").read_text() == history  # no epoch re-run
    assert json.loads((d / "summary.json").read_text())["epochs"] == 2
    assert not (d / rundir.FINISHING).exists() and rundir.state(d) == "finished"


@pytest.mark.parametrize("popsize", [5, 8])
def test_pycma_state_as_data_resumes_exactly(tmp_path, popsize):
    """pycma's strategy written as data and read onto a new one samples what the original does
    (popsize 5: pycma's selective mirrors, a lazily made attribute)."""
    from swarmlab.components.optimizers.cmaes import es_state, import_cma, restore_es

    cma = import_cma()

    def make():
        return cma.CMAEvolutionStrategy([0.5] * 6, 0.2, {"bounds": [0, 1], "popsize": popsize, "seed": 3,
                                                         "verbose": -3, "maxiter": np.inf,
                                                         "verb_filenameprefix": str(tmp_path / "outcmaes") + "/"})

    def epoch(es):
        xs = es.ask()
        es.tell(xs, [float(np.sum((np.asarray(x) - 0.3) ** 2)) for x in xs])
        es.logger.add()
        return np.array(xs)

    es = make()
    for _ in range(4):
        epoch(es)
    saved = checkpoints.loads(checkpoints.dumps({"es": es_state(es), "np": np.random.get_state()}))
    straight = [epoch(es) for _ in range(8)]
    resumed = restore_es(make(), saved["es"])
    np.random.set_state(saved["np"])
    again = [epoch(resumed) for _ in range(8)]
    assert all(np.array_equal(a, b) for a, b in zip(straight, again))
    assert resumed.sigma == es.sigma and resumed.countevals == es.countevals
