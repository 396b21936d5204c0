"""The shipped example plugins (plugins/): each one's compiled part checked by hand, and each
run inside the compiled batch episode; plugin loading and its failure modes."""
import json
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from conftest import ROOT, SMOKE, run_cli

sys.path.insert(0, str(ROOT / "plugins"))
import aggregation  # noqa: E402
import polarisation  # noqa: E402
import rate_encoder  # noqa: E402
import two_zone  # noqa: E402
import vote_decoder  # noqa: E402

from swarmlab.core import assembly  # noqa: E402
from swarmlab.core.errors import ConfigError  # noqa: E402

R = 0.075


# -- aggregation ---------------------------------------------------------------------
def test_aggregation_second_moment_by_hand():
    # four bodies on the corners of a 1 m square: each is sqrt(0.5) m from the centroid
    x, y = np.array([0.0, 1.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0, 1.0])
    out = np.zeros(1)
    aggregation.tick(np.array([R]), x, y, np.ones(4), np.zeros(4), 4, out)
    assert out[0] == pytest.approx(4 * 0.5 / (4 * R * R))


def test_aggregation_packed_cluster_scores_one_and_spread_swarm_less():
    # three touching bodies (a triangle of side 2r) are the tightest cluster of three
    assert aggregation.packed_second_moment(3) == pytest.approx(1.0)  # 3 * (1/sqrt(3))^2 diameters^2
    agg = aggregation.Aggregation(aggregation.AggregationConfig(window=1))
    agg.u_pack = aggregation.packed_second_moment(3)
    tri = np.array([[0.0, 0.0], [2 * R, 0.0], [R, R * math.sqrt(3)]])
    out = np.zeros(1)
    aggregation.tick(np.array([R]), tri[:, 0], tri[:, 1], np.ones(3), np.zeros(3), 3, out)
    assert agg.reduce(out[None, None])[0] == pytest.approx(1.0)
    aggregation.tick(np.array([R]), 3 * tri[:, 0], 3 * tri[:, 1], np.ones(3), np.zeros(3), 3, out)
    assert agg.reduce(out[None, None])[0] == pytest.approx(1 / 9)  # 3x the spread: 9x the moment


def test_aggregation_in_the_compiled_episode():
    ep = assembly.episode_for(["fitness=aggregation", "world.ticks=100", "fitness.window=50"])
    still = ep.run([np.full(4, 0.5)], spawn_seeds=[0], record=True)  # zero controls
    traj = still.trajectory[0, 0]
    xy = traj[-1, :, :2]
    u = ((xy - xy.mean(axis=0)) ** 2).sum() / (4 * R * R)
    assert still.scores[0, 0] == pytest.approx(aggregation.packed_second_moment(10) / u)
    assert still.series.shape[-1] == 1


# -- two-zone sensor ------------------------------------------------------------------
@pytest.mark.parametrize("other,want", [((0.3, 0.0), 2), ((2.0, 0.0), 1), ((4.0, 0.0), 0), ((0.0, 1.0), 0)])
def test_two_zone_readings(other, want):
    s = two_zone.TwoZone(two_zone.TwoZoneConfig(near=0.5))
    x, y = np.array([0.0, other[0]]), np.array([0.0, other[1]])
    hx, hy = np.array([1.0, -1.0]), np.array([0.0, 0.0])  # agent 0 looks along +x, the other away
    reading = np.zeros(2, np.int64)
    two_zone.sense(s.kernel_params(), x, y, hx, hy, R, 2, reading, 0, 0)
    assert reading[0] == want


def test_two_zone_gives_the_snn_three_inputs():
    ep = assembly.episode_for(["sensor=two_zone", "controller=snn", "optimizer=eons", "world.ticks=50",
                               "fitness.window=20"])
    assert ep.encoder.n_inputs == 3 and len(ep.controller.template().inputs) == 3
    res = ep.run([ep.controller.template()], spawn_seeds=[0], record=True)
    assert set(np.unique(res.trajectory[0, 0, :, :, 3])) <= {0.0, 1.0, 2.0}


# -- rate-code encoder ------------------------------------------------------------------
def test_rate_code_spreads_spikes_over_the_window():
    p = rate_encoder.RateCode(rate_encoder.RateCodeConfig(spikes=[2, 5], cycles=10)).kernel_params()
    inputs, offsets, charges = (np.zeros(10, np.int64) for _ in range(3))
    assert rate_encoder.encode(p, 1, inputs, offsets, charges) == 5
    assert list(offsets[:5]) == [0, 2, 4, 6, 8] and set(inputs[:5]) == {0} and set(charges[:5]) == {255}
    assert rate_encoder.encode(p, 0, inputs, offsets, charges) == 2 and list(offsets[:2]) == [0, 5]


def test_rate_code_drives_one_input_in_the_episode():
    from swarmlab.snn.network import Network

    ep = assembly.episode_for(["controller=snn", "optimizer=eons", "encoder=rate_code", "encoder.spikes=[0,0]",
                               "world.ticks=60", "fitness.window=30"])
    assert ep.encoder.n_inputs == 1
    net = Network.template(1, 4)
    net.add_edge(net.inputs[0], net.outputs[1], 127, 1)
    moving = assembly.episode_for(["controller=snn", "optimizer=eons", "encoder=rate_code", "encoder.spikes=[10,10]",
                                   "world.ticks=60", "fitness.window=30"])
    a = ep.run([net], spawn_seeds=[0], record=True).trajectory[0, 0]
    b = moving.run([net], spawn_seeds=[0], record=True).trajectory[0, 0]
    assert np.array_equal(a[0, :, :2], a[-1, :, :2])  # no spikes, no motion
    assert np.abs(b[-1, :, :2] - b[0, :, :2]).max() > 0.1  # spikes reach output 1: forward


def test_rate_code_refuses_too_many_spikes():
    with pytest.raises(ConfigError, match="encoder.spikes"):
        rate_encoder.RateCodeConfig(spikes=[0, 11], cycles=10)


# -- voting decoder ---------------------------------------------------------------------
def test_vote_decoder_picks_the_most_fired_output():
    p = vote_decoder.Vote(vote_decoder.VoteConfig()).kernel_params()
    assert vote_decoder.decode(p, np.array([1, 7, 3, 0]), 0.2, 2.0) == pytest.approx((0.1, 2.0))
    assert vote_decoder.decode(p, np.array([4, 4, 0, 0]), 0.2, 2.0) == pytest.approx((0.2, 0.0))  # tie: lower index
    assert vote_decoder.decode(p, np.zeros(4, np.int64), 0.2, 2.0) == (0.0, 0.0)


def test_vote_decoder_sets_the_output_count():
    ep = assembly.episode_for(["controller=snn", "optimizer=eons", "decoder=vote",
                               "decoder.actions=[[1.0,0.0],[0.0,1.0],[0.0,-1.0]]", "world.ticks=40", "fitness.window=20"])
    assert ep.decoder.n_outputs == 3 and len(ep.controller.template().outputs) == 3
    assert np.isfinite(ep.run([ep.controller.template()], spawn_seeds=[0]).scores).all()


def test_vote_decoder_takes_integer_actions():
    """`[[1,0],[0,1]]` is what a user types: nested ints become the same floats."""
    ep = assembly.episode_for(["controller=snn", "optimizer=eons", "decoder=vote", "decoder.actions=[[1,0],[0,-1]]"])
    np.testing.assert_array_equal(ep.decoder.kernel_params(), [1.0, 0.0, 0.0, -1.0])
    for bad in ("[[1,0],[0,2]]", "[1,0]", "[[1,x]]", "[[true,0]]"):
        with pytest.raises(ConfigError, match=r"decoder.actions"):
            assembly.episode_for(["controller=snn", "optimizer=eons", "decoder=vote", f"decoder.actions={bad}"])


# -- loading -------------------------------------------------------------------------------
def test_every_module_imports_on_its_own():
    """No import cycles: each module imports first in a fresh interpreter."""
    import pkgutil

    import swarmlab

    names = ["swarmlab"] + [m.name for m in pkgutil.walk_packages(swarmlab.__path__, "swarmlab.")
                            if not m.name.startswith("swarmlab.conf")]
    code = "import importlib, sys\nfor n in sys.argv[1:]:\n    importlib.import_module(n)\n"
    for name in names:  # one interpreter each: an import order that only works after another module is a cycle
        r = subprocess.run([sys.executable, "-c", code, name], capture_output=True, text=True, cwd=ROOT, timeout=120)
        assert r.returncode == 0, f"{name}: {r.stderr[-800:]}"


def _bad_plugin(tmp_path, name, source):
    d = tmp_path / "bad"
    d.mkdir(exist_ok=True)
    (d / f"{name}.py").write_text(textwrap.dedent(source))
    return d


GOOD_FITNESS = '''
    from dataclasses import dataclass
    from swarmlab.core.contracts import Fitness
    from swarmlab.core.registry import fitnesses

    @dataclass
    class C:
        name: str = "{name}"

    @fitnesses.register("{name}", C)
    class F(Fitness):
        kernel_module = __name__
        n_features = 1
        def reduce(self, series):
            return series[..., 0].mean(axis=-1)
    {tail}
'''


STATEFUL_WORLD_WITHOUT_INIT = '''
    from dataclasses import dataclass
    from numba import njit
    from swarmlab.core.contracts import World
    from swarmlab.core.registry import worlds

    @dataclass
    class C:
        name: str = "forgetful"

    @worlds.register("forgetful", C)
    class W(World):
        kernel_module = __name__
        stateful = True
        def spawn(self, seeds):
            raise RuntimeError("never reached")

    @njit
    def collide(p, x, y, n, sx, sy, state):
        pass
'''


@pytest.mark.parametrize("case,source,needle", [
    ("import", "import nowhere_to_be_found\n", "plugin failed to import: ModuleNotFoundError"),
    ("duplicate", GOOD_FITNESS.format(name="circliness", tail=""), "fitness=circliness is already registered by"),
    ("contract", GOOD_FITNESS.format(name="nokernel", tail="").replace("        kernel_module = __name__\n", ""),
     "does not meet the fitness contract: missing kernel_module"),
    ("kernel", GOOD_FITNESS.format(name="notick", tail=""), "kernel_module notick_plugin does not define tick"),
    ("stateful", STATEFUL_WORLD_WITHOUT_INIT, "kernel_module stateful_plugin does not define init"),
])
def test_a_broken_plugin_is_refused_in_one_line(tmp_path, case, source, needle):
    d = _bad_plugin(tmp_path, "notick_plugin" if case == "kernel" else f"{case}_plugin", source)
    r = run_cli(["epochs=1", "~reporter.mlflow"], cwd=tmp_path, env={"SWARMLAB_PLUGINS": str(d)})
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1, r.stderr[-2000:]
    assert needle in lines[0] and ("bad" in lines[0] or "_plugin" in lines[0]), lines[0]
    assert not (tmp_path / "outputs").exists()


def test_bad_plugin_yaml_and_missing_plugin_dir(tmp_path):
    d = tmp_path / "p"
    (d / "conf" / "experiment").mkdir(parents=True)
    (d / "conf" / "experiment" / "broken.yaml").write_text("defaults: [\n  - : :\n")
    r = run_cli(["epochs=1"], cwd=tmp_path, env={"SWARMLAB_PLUGINS": str(d)})
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "broken.yaml" in lines[0], r.stderr
    r = run_cli(["epochs=1"], cwd=tmp_path, env={"SWARMLAB_PLUGINS": str(tmp_path / "missing")})
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "missing" in lines[0] and "does not exist" in lines[0]


def test_plugin_presets_from_any_directory(tmp_path):
    """plugins/conf/experiment/*.yaml compose like built-in presets, from outside the checkout."""
    args = ["experiment=aggregation_symbolic", "epochs=1", "optimizer.popsize=4", "world.ticks=60",
            "fitness.window=30", "~reporter.mlflow", "figures=false", "progress=false"]
    r = run_cli(args, cwd=tmp_path, env={"SWARMLAB_PLUGINS": str(ROOT / "plugins")})
    assert r.returncode == 0, r.stderr[-2000:]
    summary = json.loads(next(tmp_path.glob("outputs/runs/*/*/summary.json")).read_text())
    assert summary["components"]["fitness"] == "aggregation"
    r = run_cli(["--help"], cwd=tmp_path, env={"SWARMLAB_PLUGINS": str(ROOT / "plugins")})
    # --help imports no plugin code: the plugins' YAML presets are listed, an option a plugin
    # registers only in Python (sensor=two_zone) is not (docs/plugins.md)
    assert "aggregation_snn" in r.stdout and "two_zone" not in r.stdout


def test_entry_point_plugin(tmp_path):
    """An installed package's `swarmlab.plugins` entry point is loaded like a plugin folder."""
    site = tmp_path / "site"
    (site / "mypkg").mkdir(parents=True)
    (site / "mypkg" / "__init__.py").write_text(textwrap.dedent(GOOD_FITNESS.format(name="ep_mean", tail='''
    from numba import njit

    @njit(cache=True)
    def tick(p, x, y, hx, hy, n, out):
        out[0] = x.mean()
    ''')))
    dist = site / "mypkg-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: mypkg\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[swarmlab.plugins]\nmypkg = mypkg\n")
    env = {"PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")])}
    r = run_cli(["fitness=ep_mean", "epochs=1", "optimizer.popsize=4", "world.ticks=30", "~reporter.mlflow",
                 "figures=false", "progress=false"], cwd=tmp_path, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    summary = json.loads(next(tmp_path.glob("outputs/runs/*/*/summary.json")).read_text())
    assert summary["components"]["fitness"] == "ep_mean"


@pytest.mark.parametrize("evaluator", [["evaluator=joblib", "evaluator.n_jobs=2"],
                                       ["evaluator=dask", "evaluator.n_workers=2"]])
def test_plugins_load_in_worker_processes(tmp_path, evaluator):
    """A plugin fitness from $SWARMLAB_PLUGINS, evaluated in joblib / dask worker processes,
    gives the local evaluator's fitnesses to the bit."""
    if "evaluator=dask" in evaluator:
        pytest.importorskip("distributed")
    args = [*SMOKE, "fitness=aggregation", "optimizer.popsize=6"]
    env = {"SWARMLAB_PLUGINS": str(ROOT / "plugins")}
    hist = {}
    for name, extra in (("local", []), ("workers", evaluator)):
        d = tmp_path / name
        d.mkdir()
        r = run_cli([*args, *extra], cwd=d, env=env, timeout=600)
        assert r.returncode == 0, r.stderr[-2000:]
        hist[name] = json.loads(next(d.glob("outputs/runs/*/*/history.jsonl")).read_text().splitlines()[0])["train/fitness"]
    assert hist["workers"] == hist["local"]


def test_evaluate_and_plots_on_a_plugin_run(tmp_path):
    env = {"SWARMLAB_PLUGINS": str(ROOT / "plugins")}
    r = run_cli([*SMOKE, "fitness=dispersion", "epochs=2", "optimizer.popsize=4"], cwd=tmp_path, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    run = next(tmp_path.glob("outputs/runs/*/*"))
    genome = run / "best_genome.json"
    for extra, label in (([], "dispersion"), (["fitness=circliness", "fitness.window=30"], "circliness"),
                         (["fitness=aggregation", "fitness.window=30"], "aggregation")):
        out = tmp_path / f"ev_{label}.json"
        r = run_cli([f"genome={genome}", "spawns=1..2", f"output={out}", *extra], cwd=tmp_path, env=env,
                    module="swarmlab.tools.evaluate")
        assert r.returncode == 0, r.stderr[-2000:]
        ev = json.loads(out.read_text())
        assert ev["fitness"] == label and label in r.stdout and ev["seeds"] == [1, 2] and len(ev["scores"]) == 2
    r = run_cli([f"genome={genome}", "spawns=1..2", "controller=snn"], cwd=tmp_path, env=env, module="swarmlab.tools.evaluate")
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "best_genome.json" in lines[0]
    r = run_cli([str(run)], cwd=tmp_path, env=env, module="swarmlab.tools.plots")
    assert r.returncode == 0, r.stderr[-2000:]
    assert (run / "figures" / "episode.png").is_file() and (run / "figures" / "fitness.png").is_file()


# -- polarisation (a descriptor) ------------------------------------------------------
def test_polarisation_by_hand_and_inside_the_episode():
    out = np.zeros(2)
    th = np.array([0.0, 0.0, math.pi / 2, math.pi / 2])  # two east, two north: |(2, 2)| / 4
    polarisation.tick(np.array([2.0]), np.zeros(4), np.zeros(4), np.cos(th), np.sin(th), np.ones(4),
                      np.array([1.0, -1.0, 0.0, 2.0]), 4, out)
    assert out == pytest.approx([math.sqrt(8) / 4, 4 / (4 * 2.0)])
    ep = assembly.episode_for(["descriptor=polarisation", "world.ticks=60", "fitness.window=30",
                               "descriptor.window=30"])
    r = ep.run([np.array([1.0, 0.5, 1.0, 0.5])], [0])  # straight ahead at full speed: no turning
    assert r.descriptors.shape == (1, 1, 2) and r.descriptors[0, 0, 1] == 0.0
