"""The layout's promises: every module imports on its own, no import cycle except registration,
and the experiment loop reaches no renderer and no tracker (they are reporters)."""
import ast
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest

from conftest import ROOT

PACKAGE = ROOT / "swarmlab"
# registration: the registry imports the built-ins and the plugins, which import the registry back
REGISTRATION = {("swarmlab.core.registry", "swarmlab.components"), ("swarmlab.core.registry", "swarmlab.core.plugins")}


def modules() -> dict[str, object]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def import_graph() -> dict[str, set[str]]:
    """module -> the swarmlab modules it imports anywhere (module level or inside functions)."""
    mods = modules()
    graph = {}
    for name, path in mods.items():
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                found.add(node.module)
                found.update(f"{node.module}.{a.name}" for a in node.names)
        edges = set()
        for target in found:
            while target and target not in mods:
                target = target.rpartition(".")[0]
            if target and target not in (name, "swarmlab") and (name, target) not in REGISTRATION:
                edges.add(target)
        graph[name] = edges
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def reach(graph: dict[str, set[str]], start: str) -> set[str]:
    seen, todo = set(), [start]
    while todo:
        for w in graph[todo.pop()] - seen:
            seen.add(w)
            todo.append(w)
    return seen


def test_no_import_cycle_except_registration():
    found = cycles(import_graph())
    assert found == [], f"import cycles: {found}"


def test_the_cycle_check_finds_a_cycle():
    graph = import_graph()
    graph["swarmlab.core.errors"] = graph["swarmlab.core.errors"] | {"swarmlab.run.experiment"}
    assert any("swarmlab.core.errors" in c and "swarmlab.run.experiment" in c for c in cycles(graph))


def test_the_experiment_loop_reaches_no_renderer_and_no_tracker():
    reached = reach(import_graph(), "swarmlab.run.experiment")
    assert not {m for m in reached if m.startswith("swarmlab.tools.")}, reached
    assert "swarmlab.run.tracking" not in reached and "swarmlab.components.reporters" not in reached
    imported = set()
    for m in ("swarmlab.run.experiment", *reached):
        path = modules()[m]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                imported.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module:
                imported.add(node.module.split(".")[0])
    assert not imported & {"mlflow", "matplotlib", "tqdm", "imageio", "imageio_ffmpeg"}, imported


def _import_alone(name: str) -> tuple[str, int, str]:
    r = subprocess.run([sys.executable, "-c", f"import {name}"], capture_output=True, text=True, timeout=300,
                       cwd=ROOT)
    return name, r.returncode, r.stderr.strip().splitlines()[-1] if r.stderr.strip() else ""


@pytest.mark.slow
def test_every_module_imports_alone():
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(_import_alone, sorted(modules())))
    failed = [(n, err) for n, rc, err in results if rc != 0]
    assert not failed, failed
    assert len(results) >= 40
