"""The bad-input corpus (tests/data/bad_inputs_corpus.yaml): every tool, as a user runs it.

Each case is one real process of one entry point (`python -m swarmlab`, `python -m
swarmlab.tools.<tool>`) in a folder of its own, which is also its working directory. It must
end with exit 2, exactly one line on stderr naming the field or file at fault, no traceback,
within the time limit (no hang), and leave the folder as it was: every path, kind, size, mode
and byte listed before and after.

The processes of the selected cases run a few at a time in one fixture (the corpus is a few
hundred interpreter starts), and each case is then its own test. Compiled-code caches
(`__pycache__`, numba's index files beside a plugin) are not the case's output and are not
listed.
"""
from __future__ import annotations

import hashlib
import json
import os
import shlex
import shutil
import sqlite3
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import yaml

from conftest import DATA, ROOT, SMOKE, TEST_DATA

CORPUS = yaml.safe_load((TEST_DATA / "bad_inputs_corpus.yaml").read_text())
BY_ID = {c["id"]: c for c in CORPUS}
PLUGINS = TEST_DATA / "bad_plugins"
SEVEN = DATA / "networks" / "authors_mill_7node.json"
# seconds: a refusal takes one or two, a plugin's compile minutes on a loaded machine; a case past this is a hang
TIMEOUT = float(os.environ.get("SWARMLAB_CORPUS_TIMEOUT", 600))
JOBS = int(os.environ.get("SWARMLAB_CORPUS_JOBS", max(2, min(4, os.cpu_count() or 2))))  # processes at once
TOOLS = {"swarmlab": "swarmlab", **{t: f"swarmlab.tools.{t}" for t in
                                    ("evaluate", "animate", "viewer", "report", "plots", "archive")}}
KEYS = {"id", "tool", "args", "names", "files", "links", "dirs", "rm", "fifo", "sqlite", "deep_json", "network",
        "plugins", "env", "bare"}


def _kind(p: Path) -> str:
    if p.is_symlink():
        return "link:" + os.readlink(p)
    if p.is_dir():
        return "dir"
    if p.is_file():
        return "file:" + hashlib.sha1(p.read_bytes()).hexdigest()
    return "special"


def listing(d: Path) -> list[tuple]:
    out = []
    for p in sorted(d.rglob("*")):
        rel = p.relative_to(d)
        if "__pycache__" in rel.parts or p.suffix in (".nbi", ".nbc"):
            continue
        info = p.lstat()
        out.append((str(rel), _kind(p), info.st_size if p.is_file() else 0, oct(info.st_mode)))
    return out


def _fill(text: str, tmp: Path) -> str:
    return text.replace("{tmp}", str(tmp)).replace("{run}", str(tmp / "run")).replace("{seven}", str(SEVEN))


def _network(spec: dict) -> str:
    d = json.loads(SEVEN.read_text())
    if "edge_to" in spec:
        d["Edges"][0]["to"] = spec["edge_to"]
    if "threshold" in spec:
        d["Nodes"][0]["values"][0] = spec["threshold"]
    if "weight" in spec:
        d["Edges"][0]["values"][0] = spec["weight"]
    if "delay" in spec:
        d["Edges"][0]["values"][1] = spec["delay"]
    return json.dumps(d)


def prepare(case: dict, tmp: Path, finished: Path) -> None:
    """The case's folder as the case describes it."""
    tmp.mkdir(parents=True)
    if "{run}" in case.get("args", "") or any("run/" in k for k in (*case.get("files", {}), *case.get("rm", []),
                                                                    *case.get("dirs", []), *case.get("links", {}),
                                                                    case.get("fifo", ""))):
        shutil.copytree(finished, tmp / "run", symlinks=True)
    for rel in case.get("rm", []):
        (tmp / rel).unlink()
    for rel in case.get("dirs", []):
        (tmp / rel).mkdir(parents=True)
    for rel, text in case.get("files", {}).items():
        (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp / rel).write_text(_fill(text, tmp))
    for rel, target in case.get("links", {}).items():
        (tmp / rel).symlink_to(_fill(target, tmp))
    if "fifo" in case:
        os.mkfifo(tmp / case["fifo"])
    if "sqlite" in case:  # a SQLite database of another program
        with sqlite3.connect(tmp / case["sqlite"]) as db:
            db.execute("CREATE TABLE notes (id INTEGER PRIMARY KEY, text TEXT)")
            db.execute("INSERT INTO notes (text) VALUES ('not an MLflow store')")
        db.close()
    if "deep_json" in case:
        (tmp / case["deep_json"]).write_text("[" * 100_000 + "]" * 100_000)
    if "network" in case:
        (tmp / case["network"]["file"]).write_text(_network(case["network"]))
    if case.get("plugins"):
        (tmp / "plugins").mkdir()
        for name in case["plugins"]:
            shutil.copy(PLUGINS / f"{name}.py", tmp / "plugins" / f"{name}.py")


def command(case: dict, tmp: Path) -> list[str]:
    tool = case.get("tool", "swarmlab")
    args = [_fill(a, tmp) for a in shlex.split(case.get("args", ""))]
    if tool == "swarmlab" and not case.get("bare"):
        args = [*SMOKE, *args]
    return [sys.executable, "-m", TOOLS[tool], *args]


def environment(case: dict, tmp: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("MLFLOW_TRACKING_URI", "SWARMLAB_PLUGINS",
                                                            "SWARMLAB_PLUGINS_REPORTED", "DISPLAY",
                                                            "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *[p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]])
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.update({k: _fill(v, tmp) for k, v in case.get("env", {}).items()})
    return env


def run_case(case: dict, tmp: Path, finished: Path) -> dict:
    try:
        return _run_case(case, tmp, finished)
    except Exception as exc:  # the case itself is broken: that case fails, the others still run
        return {"code": "harness", "stderr": f"{type(exc).__name__}: {exc}", "before": [], "after": [], "seconds": 0.0}


def _run_case(case: dict, tmp: Path, finished: Path) -> dict:
    prepare(case, tmp, finished)
    before = listing(tmp)
    start = time.perf_counter()
    try:
        r = subprocess.run(command(case, tmp), cwd=tmp, env=environment(case, tmp), capture_output=True, text=True,
                           timeout=TIMEOUT, stdin=subprocess.DEVNULL)
        code, err = r.returncode, r.stderr
    except subprocess.TimeoutExpired as exc:
        code, err = "hang", (exc.stderr or b"").decode(errors="replace") if isinstance(exc.stderr, bytes) \
            else (exc.stderr or "")
    return {"code": code, "stderr": err, "before": before, "after": listing(tmp),
            "seconds": time.perf_counter() - start}


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished symbolic run (a real one, in seconds) with a test file, copied into the cases that name {run}."""
    base = tmp_path_factory.mktemp("finished")
    d = base / "run"
    r = subprocess.run([sys.executable, "-m", "swarmlab", *SMOKE, "optimizer.popsize=6", "seed=1", "epochs=2",
                        f"hydra.run.dir={d}"], cwd=base, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    (d / "test.json").write_text('{"seeds": [1, 2, 3], "scores": [0.1, 0.2, 0.3], "mean": 0.2, "std": 0.1}\n')
    return d


@pytest.fixture(scope="module")
def results(request, finished, tmp_path_factory) -> dict:
    """Every selected case's process, JOBS at a time."""
    wanted = [item.callspec.params["case_id"] for item in request.session.items
              if getattr(item, "originalname", None) == "test_case" and hasattr(item, "callspec")]
    base = tmp_path_factory.mktemp("corpus")
    # first one case of each plugin set and tool: its episode kernel compiles once, and the
    # other cases of that set find it in the cache instead of compiling it side by side
    first, seen = [], set()
    for cid in wanted:
        case = BY_ID[cid]
        key = (case.get("tool", "swarmlab"), tuple(case.get("plugins", ())))
        if key[1] and key not in seen:
            seen.add(key)
            first.append(cid)
    start = time.perf_counter()
    out = {}
    with ThreadPoolExecutor(JOBS) as pool:
        for stage in (first, [cid for cid in wanted if cid not in first]):
            futures = {cid: pool.submit(run_case, BY_ID[cid], base / cid, finished) for cid in stage}
            out.update({cid: f.result() for cid, f in futures.items()})
    wall = time.perf_counter() - start
    if os.environ.get("SWARMLAB_CORPUS_RECORD"):  # a record of every case's outcome (before / after figures)
        Path(os.environ["SWARMLAB_CORPUS_RECORD"]).write_text(json.dumps(
            {"wall_seconds": wall, "jobs": JOBS, "cases": {cid: {k: r[k] for k in ("code", "stderr", "seconds")}
                                                           | {"changed": r["after"] != r["before"]}
                                                           for cid, r in out.items()}}, indent=1))
    slowest = sorted(out.items(), key=lambda kv: -kv[1]["seconds"])[:5]
    print(f"\nbad-input corpus: {len(out)} cases in {wall:.1f} s with {JOBS} at a time; slowest: "
          + ", ".join(f"{cid} {r['seconds']:.1f} s" for cid, r in slowest))
    return out


def test_the_corpus_is_well_formed():
    assert len(CORPUS) >= 200, len(CORPUS)
    assert len(BY_ID) == len(CORPUS), "duplicate ids"
    for case in CORPUS:
        assert set(case) <= KEYS and {"id", "names"} <= set(case), case
        assert case.get("tool", "swarmlab") in TOOLS, case
        for name in case.get("plugins", []):
            assert (PLUGINS / f"{name}.py").is_file(), name
    assert {c.get("tool", "swarmlab") for c in CORPUS} == set(TOOLS)  # every tool has cases


@pytest.mark.parametrize("case_id", sorted(BY_ID))
def test_case(case_id, results):
    case, r = BY_ID[case_id], results[case_id]
    lines = [ln for ln in r["stderr"].splitlines() if ln.strip()]
    assert r["code"] != "harness", r["stderr"]
    assert r["code"] != "hang", f"no answer in {TIMEOUT} s; stderr: {r['stderr'][-2000:]}"
    assert "Traceback" not in r["stderr"], r["stderr"][-3000:]
    assert r["code"] == 2, f"exit {r['code']}; stderr: {r['stderr'][-2000:]}"
    assert len(lines) == 1, r["stderr"][-2000:]
    needle = str(case["names"]).replace("{run}", "run").replace("{tmp}/", "")
    assert needle in lines[0], lines[0]
    assert r["after"] == r["before"], f"the folder changed: {sorted(set(r['after']) ^ set(r['before']))[:10]}"


@pytest.mark.parametrize("tool, args", [("swarmlab", ["--help"]), ("swarmlab", ["--hydra-help"]),
                                        ("evaluate", ["--help"]), ("report", ["-h"]), ("plots", ["--help"])])
def test_help_runs_no_plugin(tmp_path, tool, args):
    """./plugins/*.py is imported only by a command that builds components: not for --help."""
    (tmp_path / "plugins").mkdir()
    shutil.copy(PLUGINS / "help_marker.py", tmp_path / "plugins" / "help_marker.py")
    r = subprocess.run([sys.executable, "-m", TOOLS[tool], *args], cwd=tmp_path, env=environment({}, tmp_path),
                       capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip()
    assert not (tmp_path / "plugin_was_imported").exists()


def test_a_command_that_builds_components_loads_the_plugins(tmp_path):
    """The other side of test_help_runs_no_plugin: a refused run still loads ./plugins first."""
    (tmp_path / "plugins").mkdir()
    shutil.copy(PLUGINS / "help_marker.py", tmp_path / "plugins" / "help_marker.py")
    r = subprocess.run([sys.executable, "-m", "swarmlab", *SMOKE, "world.n_agents=0"], cwd=tmp_path,
                       env=environment({}, tmp_path), capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 2 and "world.n_agents" in r.stderr
    assert (tmp_path / "plugin_was_imported").exists()
