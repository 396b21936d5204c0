"""Components own their presentation and checks: the animation's network panel traces any
encoder's spikes, labels come from the encoder and decoder, the sensor draws itself, the
episode figure has an axis per feature unit, the report's thresholds are the fitness's, and
genome-file checks and cost estimates are the controller's. The shared tools name no built-in."""
import ast
import json
import re
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import DATA, ROOT
from swarmlab.core import assembly, registry
from swarmlab.core.errors import ConfigError

sys.path.insert(0, str(ROOT / "plugins"))
import rate_encoder  # noqa: E402
import vote_decoder  # noqa: E402

# an encoder plugin that knows nothing of the animation: one input neuron, reading h -> 1 + 2 h
# spikes of charge 200 at cycles 0, 2, 4, ... (no `spikes`, no `input_labels` of its own)
BURST = textwrap.dedent('''
    from dataclasses import dataclass

    import numpy as np
    from numba import njit

    from swarmlab.core.contracts import Encoder
    from swarmlab.core.registry import encoders


    @dataclass
    class BurstConfig:
        name: str = "presentation_burst"


    @encoders.register("presentation_burst", BurstConfig)
    class Burst(Encoder):
        kernel_module = __name__
        n_inputs = 1
        max_spikes = 5

        def kernel_params(self):
            return np.zeros(1, np.int64)


    @njit(cache=True)
    def encode(p, h, inputs, offsets, charges):
        k = 1 + 2 * h
        for s in range(k):
            inputs[s] = 0
            offsets[s] = 2 * s
            charges[s] = 200
        return k
''')


@pytest.fixture(scope="module")
def burst_recording(tmp_path_factory):
    """A network under the plugin encoder, recorded for the animation."""
    import os

    from swarmlab.core.plugins import load_plugins
    from swarmlab.snn.network import Network
    from swarmlab.tools import animate

    folder = tmp_path_factory.mktemp("presentation_plugins")
    (folder / "presentation_burst.py").write_text(BURST)
    saved = {k: os.environ.get(k) for k in ("SWARMLAB_PLUGINS", "PYTHONPATH")}
    os.environ["SWARMLAB_PLUGINS"] = str(folder)
    try:
        load_plugins()  # loaded like any plugin folder named in $SWARMLAB_PLUGINS
    finally:
        for k, v in saved.items():
            os.environ.pop(k, None) if v is None else os.environ.__setitem__(k, v)
    episode = assembly.episode_for(["controller=snn", "optimizer=eons", "encoder=presentation_burst",
                                    "world.ticks=60", "fitness.window=30"])
    net = Network.template(1, 4)
    net.add_edge(net.inputs[0], net.outputs[1], 127, 1)  # forward
    net.add_edge(net.inputs[0], net.outputs[3], 127, 2)  # and turning
    return episode, net, animate.record(episode, net, 0)


# -- the network panel -------------------------------------------------------------------------
def test_plugin_encoder_spikes_appear_in_the_panel(burst_recording):
    from swarmlab.tools import animate

    episode, net, rec = burst_recording
    assert type(episode.encoder).__module__ == "presentation_burst"
    scene = animate.Scene(rec, agent=0, width=640)
    view = scene.view
    assert view.trace is not None and view.fired.any()
    inp = view.ids.index(net.inputs[0])
    assert view.trace.spikes[:, inp].sum() >= rec.ticks  # at least one input spike a tick
    frame = scene.frame_rgba(30)
    x0, y0 = scene.raster_box
    h, w = scene.raster_img.shape[:2]
    top = frame.shape[0] - y0 - h
    raster = frame[top:top + h, x0:x0 + w, :3]
    assert (raster == 0).all(axis=-1).sum() > 50  # the raster's spikes are black marks
    assert (scene.raster_img[..., :3] == 0).all(axis=-1).any(axis=1).sum() >= 1  # on the input's row at least
    assert rec.codec["input_labels"] == ["in0"]  # the contract's default label
    assert rec.codec["output_labels"] == ["out0: -v", "out1: +v", "out2: -w", "out3: +w"]  # the decoder's
    for t in (0, 59):
        scene.frame(t)
    assert scene.controls_text.get_text().startswith("h=")  # traced, not "(no trace ...)"


def test_plugin_encoder_trace_is_the_agents_own_network(burst_recording):
    """Decoding the traced counts gives the turn rate the agent really turned with."""
    from swarmlab.tools import animate

    episode, _, rec = burst_recording
    for agent in (0, 4):
        view = animate.NetworkView(rec, agent)
        _, heading0 = episode.world.spawn([0])
        heading = np.concatenate([[heading0[0, agent]], rec.trajectory[:, agent, 2]])
        turned = np.angle(np.exp(1j * np.diff(heading))) / episode.dynamics.cfg.dt
        assert np.allclose(view.controls[:, 1], turned, atol=1e-9)
        assert np.abs(view.controls[:, 1]).max() > 0


def test_inspect_trace_takes_an_encoder():
    from swarmlab.components.encoders import OneHotConfig, OneHotEncoder
    from swarmlab.snn.inspect import trace
    from swarmlab.snn.network import Network

    net = Network.load(DATA / "networks" / "authors_mill_7node.json")
    readings = [0, 1, 1, 0, 1, 0, 0, 1] * 4
    plain = trace(net, readings)
    onehot = trace(net, readings, encoder=OneHotEncoder(OneHotConfig()))
    assert np.array_equal(plain.spikes, onehot.spikes) and np.array_equal(plain.counts, onehot.counts)
    weak = trace(net, readings, encoder=OneHotEncoder(OneHotConfig(value=0.2)))  # charge 51, not 255
    assert not np.array_equal(plain.charges, weak.charges)


# -- encoder, decoder, sensor ------------------------------------------------------------------
def test_encoder_spikes_are_the_compiled_encode():
    from swarmlab.components.encoders import OneHotConfig, OneHotEncoder

    enc = OneHotEncoder(OneHotConfig(cycles=4, value=0.5))
    inputs, offsets, charges = enc.spikes(1)
    assert list(inputs) == [1] * 4 and list(offsets) == [0, 1, 2, 3] and list(charges) == [127] * 4
    assert enc.input_labels() == ["in0 (h=0)", "in1 (h=1)"]
    code = rate_encoder.RateCode(rate_encoder.RateCodeConfig(spikes=[2, 5], cycles=10))
    inputs, offsets, charges = code.spikes(1)
    assert list(offsets) == [0, 2, 4, 6, 8] and set(inputs) == {0} and set(charges) == {255}
    assert len(code.spikes(0)[0]) == 2 and code.input_labels() == ["in0 (2/5 spikes)"]


def test_decoder_labels_and_decoding():
    from swarmlab.components.decoders import RateConfig, RateDecoder

    rate = RateDecoder(RateConfig(sign_v=-1.0))
    assert rate.output_labels() == ["out0: +v", "out1: -v", "out2: -w", "out3: +w"]
    vote = vote_decoder.Vote(vote_decoder.VoteConfig())
    assert vote.output_labels() == ["out0: +1v +0w", "out1: +0.5v +1w", "out2: +0.5v -1w", "out3: +0v +1w"]
    assert vote.decode_counts([0, 3, 1, 0], 0.2, 2.0) == pytest.approx((0.1, 2.0))  # the contract's default


def test_sensor_draws_its_own_region():
    from swarmlab.components.sensors import BinaryCone, BinaryConeConfig
    from swarmlab.core.contracts import Sensor

    cone = BinaryCone(BinaryConeConfig(range=2.0, fov=0.5))
    x, y, th = np.array([0.0, 1.0]), np.array([0.0, -1.0]), np.array([0.0, np.pi / 2])
    polys = cone.regions(x, y, th)
    assert polys.shape == (2, 10, 2) and np.allclose(polys[:, 0], np.column_stack([x, y]))
    assert np.allclose(np.hypot(*(polys[:, 1:] - polys[:, :1]).transpose(2, 0, 1)), 2.0)
    assert np.allclose(polys[1, 1:, 0].mean(), 1.0, atol=0.05) and (polys[1, 1:, 1] > 0.5).all()  # facing +y
    assert Sensor.regions(cone, x, y, th) is None  # the default: nothing drawn


# -- figure and report ---------------------------------------------------------------------------
class _Fitness:
    """Three features of three units, the second a plain number."""

    label = "score"
    feature_names = ("spread", "share", "moment")
    feature_units = ("m", "", "m^2")
    cfg = SimpleNamespace(window=20)

    def reduce(self, series):
        return series[..., -1, 1]


def _episode_axes(monkeypatch, episode, genome, tmp_path):
    from swarmlab.tools import plots

    figs = []
    monkeypatch.setattr(plots, "_save", lambda fig, out, **kw: figs.append(fig))
    plots.plot_episode(episode, genome, tmp_path / "episode.png", 0)
    (fig,) = figs
    return [a for a in fig.axes if a.get_xlabel() != "x (m)"]  # all but the trajectories


def _series_axes(axes):
    return {line.get_label(): a for a in axes for line in a.get_lines()}


def test_episode_figure_one_axis_per_unit(monkeypatch, tmp_path):
    T, n = 50, 3
    traj = np.zeros((T, n, 4))
    traj[:, :, 0] = np.arange(n)
    series = np.column_stack([np.linspace(0, 10, T), np.linspace(0, 1, T), np.linspace(0, 100, T)])
    result = SimpleNamespace(trajectory=traj[None, None], series=series[None, None], scores=np.array([[1.0]]))
    episode = SimpleNamespace(run=lambda *a, **k: result, world=SimpleNamespace(radius=0.075), fitness=_Fitness())
    axes = _episode_axes(monkeypatch, episode, None, tmp_path)
    assert len(axes) == 3  # "", m, m^2
    where = _series_axes(axes)
    assert where["share"] is where["score so far"] is where["sensors on (25-tick mean)"]
    assert where["spread (m)"].get_ylabel() == "m" and where["moment (m^2)"].get_ylabel() == "m^2"
    assert len({id(where[k]) for k in ("share", "spread (m)", "moment (m^2)")}) == 3
    assert axes[-1].get_xlabel() == "tick"


def test_episode_figure_plugin_fitness_unit(monkeypatch, tmp_path):
    """Aggregation's second moment (about 100 diameters^2) no longer flattens the 0-1 curves."""
    episode = assembly.episode_for(["fitness=aggregation", "world.ticks=100", "fitness.window=50"])
    axes = _episode_axes(monkeypatch, episode, np.full(4, 0.5), tmp_path)
    where = _series_axes(axes)
    moment = where["second_moment (diameters^2)"]
    assert len(axes) == 2 and moment is not where["aggregation so far"] and moment.get_ylabel() == "diameters^2"
    builtin = assembly.episode_for(["world.ticks=100", "fitness.window=50"])
    axes = _episode_axes(monkeypatch, builtin, np.full(4, 0.5), tmp_path)
    where = _series_axes(axes)
    assert len(axes) == 1 and where["fatness"] is where["tangentness"] is where["circliness so far"]


def test_report_thresholds_are_the_fitnesses():
    from swarmlab.tools import report

    assert report.fitness_thresholds("circliness") == (0.95, 0.98)
    assert report.fitness_thresholds("no_such_fitness") == ()
    history = [{"epoch": e, "train/best": b, "train/best_so_far": b, "train/mean": b, "train/fitness": [b]}
               for e, b in [(1, 0.5), (2, 0.7), (3, 0.9)]]
    runs = [report.RunData(run_dir=Path("r0"), name="p/s0", pipeline="p", seed=0, label="custom", history=history,
                           thresholds=(0.6, 0.8)),
            report.RunData(run_dir=Path("r1"), name="q/s0", pipeline="q", seed=0, label="plain", history=history)]
    groups = report.pipelines(runs)
    rows = report.comparison(groups)
    assert rows[0]["reached_0.6"] == 1 and rows[0]["epochs_to_0.8_median"] == 3.0
    assert not any(k.startswith("reached_0.9") for k in rows[0])
    table = report.markdown(rows)
    assert "epochs to 0.6 (median, reached)" in table and "epochs to 0.95" not in table
    assert report.run_rows(groups)[0]["epochs_to_0.6"] == 2
    assert "reached_0.6" not in report.comparison({"q": [runs[1]]})[0]


# -- checks and costs --------------------------------------------------------------------------
def test_genome_file_checks_are_the_controllers():
    from swarmlab.tools.evaluate import claiming_controller

    network = json.loads((DATA / "networks" / "authors_mill_7node.json").read_text())
    snn = registry.controllers.entry(claiming_controller(network)).cls
    assert snn.genome_kind == "network" and claiming_controller({"genome": [0.5] * 4}) is None
    symbolic = assembly.episode_for([]).controller
    with pytest.raises(ConfigError, match=r"g.json: genome\[1\]: expected a number in \[0, 1\], got 1.5"):
        symbolic.check_genome_data({"genome": [0.5, 1.5, 0.0, 0.0]}, "g.json")
    bad = json.loads(json.dumps(network))
    bad["Nodes"][0]["values"][0] = 5000.0
    ctrl = assembly.episode_for(["controller=snn", "optimizer=eons"]).controller
    with pytest.raises(ConfigError, match="n.json: node .* Threshold 5000 outside the declared range"):
        ctrl.check_genome_data(bad, "n.json")
    ctrl.check_genome_data(network, "n.json")
    symbolic.check_genome_data({"genome": [0.5] * 4}, "g.json")


def test_cost_estimate_is_the_controllers():
    """The preflight estimate with the controller's own part, linear in the agents."""
    import os

    from swarmlab.run import validate

    configs = assembly.component_configs(assembly.compose(["controller=snn", "optimizer=eons"]))
    est = validate.estimate(configs)
    n, ticks, spawns = est["agents"], est["ticks"], est["spawns"]
    pop, cores = est["population"], os.cpu_count() or 1
    neurons = 6 + int(configs["optimizer"].starting_nodes) * 4
    cycles = int(configs["controller"].pre) + int(configs["decoder"].cycles)
    lanes = max(n, int(registry.controllers.entry("snn").cls.lanes) // n * n)
    per_job = n * 100 * 8 + (lanes + 15) // 16 * 16 * neurons * 300 * 4
    # the optimiser's networks: every drawn neuron and synapse of the starting size
    drawn = pop * (int(configs["optimizer"].starting_nodes) + int(configs["optimizer"].starting_edges))
    memory = (2 * pop * spawns * ticks * 2 * 8 + ticks * n * 4 * 8 + pop * 2048 + pop * neurons * 64
              + drawn * validate.NETWORK_ITEM_BYTES + per_job * cores)
    work = pop * spawns * ticks * n * (validate.AGENT_TICK_SECONDS + 2e-9 * neurons * cycles)
    assert est["memory"] == memory and est["seconds"] == pytest.approx(work / cores, rel=1e-12)
    assert est["breeding_seconds"] == pytest.approx(
        (drawn + pop * int(configs["optimizer"].num_mutations)) * validate.NETWORK_ITEM_SECONDS, rel=1e-12)
    plain = validate.estimate(assembly.component_configs(assembly.compose([])))
    assert plain["seconds"] == pytest.approx(plain["population"] * plain["spawns"] * plain["ticks"]
                                             * validate.AGENT_TICK_SECONDS * plain["agents"] / cores, rel=1e-12)


def test_world_checks_its_own_room():
    from swarmlab.components.world import PlaneWorld, WorldConfig

    with pytest.raises(ConfigError, match=r"world.arena_size: 200 agents of radius 0.075 m cover 245% of a 1.2 m"):
        PlaneWorld(WorldConfig(n_agents=200)).preflight()
    PlaneWorld(WorldConfig()).preflight()
    assert PlaneWorld(WorldConfig(arena_size=2.5)).extent == 2.5


# -- the shared tools name no built-in ------------------------------------------------------------
SHARED = ["swarmlab/run/validate.py", "swarmlab/tools/animate.py", "swarmlab/tools/report.py",
          "swarmlab/tools/evaluate.py", "swarmlab/tools/plots.py"]
COMPONENT_GROUPS = ("world", "dynamics", "sensor", "controller", "encoder", "decoder", "fitness", "optimizer")


def builtin_names() -> set[str]:
    names = {e.name for g in COMPONENT_GROUPS for e in registry.REGISTRIES[g].entries()
             if e.cls.__module__.startswith("swarmlab.")}
    for g in COMPONENT_GROUPS:  # the shipped YAML variants (decoder=rate3, ...)
        names |= {p.stem for p in (ROOT / "conf" / g).glob("*.yaml")}
    return names


def _docstrings(tree) -> set[int]:
    kinds = (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)
    return {id(node.body[0].value) for node in ast.walk(tree) if isinstance(node, kinds) and node.body
            and isinstance(node.body[0], ast.Expr) and isinstance(node.body[0].value, ast.Constant)}


@pytest.mark.parametrize("module", SHARED)
def test_shared_code_names_no_builtin(module):
    """No string in the code (docstrings aside) names a built-in component, its file format or its
    processor, and no identifier is named after one."""
    names = builtin_names()
    assert {"snn", "symbolic", "onehot", "rate", "binary_cone", "circliness"} <= names
    words = sorted(names | {"Nodes", "Caspian", "caspian", "SNN"}, key=len, reverse=True)
    in_text = re.compile(r"(?<![A-Za-z0-9])(" + "|".join(map(re.escape, words)) + r")(?![A-Za-z0-9])")
    in_name = re.compile("snn|caspian|onehot|symbolic|circliness|cmaes|eons", re.IGNORECASE)
    tree = ast.parse((ROOT / module).read_text())
    docs = _docstrings(tree)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            m = in_text.search(node.value)
            if m:
                found.append(f"line {node.lineno}: string {node.value[:60]!r} names {m.group(1)!r}")
        ident = (node.id if isinstance(node, ast.Name) else node.attr if isinstance(node, ast.Attribute)
                 else node.name if isinstance(node, (ast.FunctionDef, ast.ClassDef)) else
                 node.arg if isinstance(node, ast.arg) else None)
        if ident and (in_name.search(ident) or ident in names):
            found.append(f"line {node.lineno}: identifier {ident!r}")
    assert not found, f"{module}: " + "; ".join(found)
