"""Every group is an extension point: a plugin written into a temporary folder, found
through $SWARMLAB_PLUGINS, runs end to end from the command line, and its code visibly
ran (a hand-computed effect on the score, or the files it writes)."""
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, SMOKE, run_cli
from swarmlab.components.world import PlaneWorld, WorldConfig, resolve_collisions

SOURCES = ROOT / "tests" / "data" / "extension_plugins"
TINY = [*SMOKE, "evaluator.threads=1"]  # 60 ticks: counted_ring_score's default


def plugin_dir(tmp_path: Path, *modules: str) -> Path:
    d = tmp_path / "my_plugins"
    d.mkdir(exist_ok=True)
    for m in modules:
        shutil.copy(SOURCES / f"{m}.py", d / f"{m}.py")
    return d


def swarmlab(tmp_path, plugins, args, module="swarmlab"):
    r = run_cli(args, cwd=tmp_path, module=module, env={"SWARMLAB_PLUGINS": str(plugins)})
    assert r.returncode == 0, r.stderr[-3000:]
    return r


def history(tmp_path):
    (path,) = tmp_path.glob("outputs/runs/*/*/history.jsonl")
    return [json.loads(line) for line in path.read_text().splitlines()]


def summary(tmp_path):
    (path,) = tmp_path.glob("outputs/runs/*/*/summary.json")
    return json.loads(path.read_text())


def spawn_mean_radius(n_agents=10, seed=0) -> float:
    """Mean distance from the origin of the default world's spawn: the score of a swarm that never moves."""
    pos, _ = PlaneWorld(WorldConfig(n_agents=n_agents)).spawn([seed])
    return float(np.hypot(pos[0, :, 0], pos[0, :, 1]).mean())


def test_world_plugin_spawns_and_collides(tmp_path):
    # ring of radius 2 at spawn, projected onto the unit circle by its collide, never moving:
    # the mean radius is exactly 1 (spawn alone would give 2)
    d = plugin_dir(tmp_path, "ext_world", "ext_dynamics", "ext_fitness")
    swarmlab(tmp_path, d, ["world=ring", "dynamics=still", "fitness=mean_radius", "optimizer.popsize=4", *TINY])
    for h in history(tmp_path):
        assert h["train/fitness"] == pytest.approx([1.0] * 4, abs=1e-12)


def counted_ring_score(ticks=60, window=30) -> float:
    """mean_radius of `counting_ring`: the mean of 1 + 1 / t over the window's ticks t."""
    return float(np.mean([1 + 1 / t for t in range(ticks - window + 1, ticks + 1)]))


def test_stateful_world_keeps_one_state_per_episode(tmp_path):
    """A world's state lives through its episode's ticks and belongs to that episode alone: the
    symbolic path (one episode a task) and the SNN's (several episodes of a network side by side,
    here three spawns) score the hand-computed count; a shared or fresh state would not."""
    d = plugin_dir(tmp_path, "ext_stateful_world", "ext_dynamics", "ext_fitness")
    swarmlab(tmp_path, d, ["world=counting_ring", "dynamics=still", "fitness=mean_radius", "optimizer.popsize=4",
                           *TINY])
    for h in history(tmp_path):
        assert h["train/fitness"] == pytest.approx([counted_ring_score()] * 4, rel=1e-12)
    net = forward_network(tmp_path / "forward.json")
    out = tmp_path / "snn.json"
    swarmlab(tmp_path, d, [f"genome={net}", "spawns=0..2", "world=counting_ring", "dynamics=still",
                           "fitness=mean_radius", f"output={out}"], module="swarmlab.tools.evaluate")
    assert json.loads(out.read_text())["scores"] == pytest.approx([counted_ring_score()] * 3, rel=1e-12)


def test_dynamics_plugin_runs(tmp_path):
    d = plugin_dir(tmp_path, "ext_dynamics", "ext_fitness")
    swarmlab(tmp_path, d, ["dynamics=still", "fitness=mean_radius", "optimizer.popsize=4", *TINY])
    # every candidate sits still at its spawn, whatever its genome
    assert history(tmp_path)[0]["train/fitness"] == pytest.approx([spawn_mean_radius()] * 4, rel=1e-12)


def test_fitness_plugin_scores(tmp_path):
    # genome 0.5 everywhere = zero controls: the swarm stays at its spawn
    d = plugin_dir(tmp_path, "ext_fitness")
    genome = tmp_path / "g.json"
    genome.write_text(json.dumps({"genome": [0.5, 0.5, 0.5, 0.5]}))
    out = tmp_path / "ev.json"
    swarmlab(tmp_path, d, [f"genome={genome}", "spawns=[0]", "fitness=mean_radius", "world.ticks=60",
                           f"output={out}"], module="swarmlab.tools.evaluate")
    ev = json.loads(out.read_text())
    assert ev["fitness"] == "mean_radius"
    assert ev["scores"] == pytest.approx([spawn_mean_radius()], rel=1e-12)


def test_sensor_plugin_drives_the_controller(tmp_path):
    # (v_a, w_a) = (0, +w_max) while the sensor sees something, (v_b, w_b) = (v_max, 0) otherwise.
    # The first tick acts on the initial reading 0 (one step of v_max * dt straight ahead); from
    # then on a sensor that always sees makes every robot spin on the spot
    d = plugin_dir(tmp_path, "ext_sensor", "ext_fitness")
    genome = tmp_path / "g.json"
    genome.write_text(json.dumps({"genome": [0.5, 1.0, 1.0, 0.5]}))
    scores = {}
    for sensor in ("always", "binary_cone"):
        out = tmp_path / f"{sensor}.json"
        swarmlab(tmp_path, d, [f"genome={genome}", "spawns=[0]", "fitness=mean_radius",
                               "world.ticks=60", f"sensor={sensor}", f"output={out}"], module="swarmlab.tools.evaluate")
        scores[sensor] = json.loads(out.read_text())["scores"][0]
    pos, heading = PlaneWorld(WorldConfig()).spawn([0])
    step = 0.2 / 7.5
    x, y = pos[0, :, 0] + step * np.cos(heading[0]), pos[0, :, 1] + step * np.sin(heading[0])
    resolve_collisions(x, y, 10, 0.075, 3, np.empty(10), np.empty(10))  # that step bumps two robots
    assert scores["always"] == pytest.approx(float(np.hypot(x, y).mean()), rel=1e-12)
    assert abs(scores["binary_cone"] - spawn_mean_radius()) > 1e-3  # the built-in sensor lets them drive


def test_controller_plugin_with_cmaes(tmp_path):
    d = plugin_dir(tmp_path, "ext_controller", "ext_fitness")
    swarmlab(tmp_path, d, ["controller=hold", "fitness=mean_radius", "optimizer.popsize=4", *TINY])
    assert history(tmp_path)[0]["train/fitness"] == pytest.approx([spawn_mean_radius()] * 4, rel=1e-12)
    assert summary(tmp_path)["components"]["controller"] == "hold"


def forward_network(path: Path) -> Path:
    """Both inputs drive output 1 (v forward) through strong synapses: under the one-hot encoder
    and the rate decoder every robot drives straight ahead."""
    from swarmlab.snn.network import Network

    net = Network.template(2, 4)
    for i in net.inputs:
        net.add_edge(i, net.outputs[1], 127, 1)
    net.save(path)
    return path


@pytest.mark.parametrize("codec", [["encoder=silent"], ["decoder=halt"]])
def test_encoder_and_decoder_plugins_run_in_the_snn(tmp_path, codec):
    d = plugin_dir(tmp_path, "ext_codec", "ext_fitness")
    net = forward_network(tmp_path / "forward.json")
    scores = {}
    for name, extra in (("plugin", codec), ("builtin", [])):
        out = tmp_path / f"{name}.json"
        swarmlab(tmp_path, d, [f"genome={net}", "spawns=[0]", "fitness=mean_radius", "world.ticks=60",
                               *extra, f"output={out}"], module="swarmlab.tools.evaluate")
        scores[name] = json.loads(out.read_text())["scores"][0]
    # the plugin stops every robot (no input spikes / no motion decoded); the built-ins let them drive
    assert scores["plugin"] == pytest.approx(spawn_mean_radius(), rel=1e-12)
    assert scores["builtin"] > spawn_mean_radius() + 0.05


def test_optimizer_evaluator_logger_plugins(tmp_path):
    d = plugin_dir(tmp_path, "ext_run", "ext_fitness")
    args = ["optimizer=fixed", "evaluator=recording", f"evaluator.path={tmp_path / 'evals.txt'}",
            "+reporter=events", f"reporter.events.path={tmp_path / 'events.jsonl'}", "fitness=mean_radius",
            "world.ticks=60", "epochs=5", "figures=false", "progress=false", "spawns.test=[]"]  # epochs only
    swarmlab(tmp_path, d, args)
    s = summary(tmp_path)
    assert s["stop_reason"] == "fixed done" and s["epochs"] == 2  # the optimiser's own stop rule
    assert s["best_genome"]["genome"] == [0.5] * 4
    assert s["best"]["train"] == pytest.approx(spawn_mean_radius(), rel=1e-12)  # zero controls: no motion
    # the fixed population is three copies of one genome: the score cache simulates it once
    assert (tmp_path / "evals.txt").read_text().split() == ["1"]
    events = [json.loads(x) for x in (tmp_path / "events.jsonl").read_text().splitlines()]
    assert [e["event"] for e in events] == ["start", "epoch", "epoch", "finish", "close"]
    assert [h["cached"] for h in history(tmp_path)] == [2, 3]
    # without the cache the evaluator gets every candidate of both epochs
    again = tmp_path / "uncached"
    again.mkdir()
    swarmlab(again, d, [*args[:2], f"evaluator.path={again / 'evals.txt'}", "~reporter.mlflow", *args[5:],
                        "cache_scores=false"])
    assert (again / "evals.txt").read_text().split() == ["3", "3"]
    assert summary(again)["best"] == s["best"]
    assert events[-1]["status"] == "FINISHED" and math.isclose(events[1]["best"], spawn_mean_radius(), rel_tol=1e-12)
