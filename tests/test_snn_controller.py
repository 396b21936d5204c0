"""The SNN controller inside the compiled episode, against the processor run tick by tick."""
import json

import numpy as np
import pytest

from conftest import run_cli
from helpers import episode_for
from swarmlab.components.decoders import RateConfig, RateDecoder
from swarmlab.snn.network import Network
from swarmlab.snn.processor import Processor


@pytest.fixture
def seven(shared_data):
    return Network.load(shared_data / "networks" / "authors_mill_7node.json")


def test_rate_decoder_values():
    d = RateDecoder(RateConfig())
    assert d.decode_counts([0, 9, 2, 0], 0.2, 2.0) == pytest.approx((0.18, -0.4))
    assert d.decode_counts([10, 0, 0, 10], 0.2, 2.0) == pytest.approx((-0.2, 2.0))
    flipped = RateDecoder(RateConfig(sign_v=-1, v_pair=[1, 0]))
    assert flipped.decode_counts([0, 9, 2, 0], 0.2, 2.0)[0] == pytest.approx(0.18)


def test_rate3_decoder_has_three_values():
    d = RateDecoder(RateConfig(levels=3))
    seen = set()
    for a in range(11):
        for b in range(11):
            v, w = d.decode_counts([a, b, b, a], 0.2, 2.0)
            seen.add((round(v, 9), round(w, 9)))
    assert {v for v, _ in seen} == {-0.2, 0.0, 0.2}
    assert {w for _, w in seen} == {-2.0, 0.0, 2.0}
    assert d.decode_counts([0, 5, 0, 6], 0.2, 2.0) == pytest.approx((0.0, 2.0))  # ties (half the window) go to 0


@pytest.mark.parametrize("pre", [3, 5])
def test_episode_matches_processor_tick_by_tick(seven, pre):
    ep, _ = episode_for(["controller=snn", f"controller.pre={pre}", "world.ticks=120", "fitness.window=60"])
    res = ep.run([seven], spawn_seeds=[4], record=True)
    traj = res.trajectory[0, 0]  # [T, N, 4]
    dt, dec = 1 / 7.5, RateDecoder(RateConfig())
    for agent in (0, 7):
        proc = Processor(seven, pre=pre)
        prev_reading, prev_heading = 0, ep.world.spawn([4])[1][0, agent]
        for t in range(traj.shape[0]):
            counts = proc.tick(prev_reading)
            _, w = dec.decode_counts(counts, 0.2, 2.0)
            assert traj[t, agent, 2] - prev_heading == pytest.approx(w * dt, abs=1e-12)
            prev_reading, prev_heading = int(traj[t, agent, 3]), traj[t, agent, 2]


@pytest.mark.parametrize("pre", [3, 5])
def test_authors_seven_node_network_mills(seven, pre):
    ep, _ = episode_for(["controller=snn", f"controller.pre={pre}"])
    res = ep.run([seven], spawn_seeds=[0, 1, 2, 3])
    assert res.scores.min() > 0.95, res.scores


def test_population_of_networks_in_one_batch(seven, shared_data):
    big = Network.load(shared_data / "networks" / "authors_mill_52node.json")
    ep, _ = episode_for(["controller=snn", "world.ticks=200", "fitness.window=100"])
    both = ep.run([seven, big, seven])
    alone = ep.run([big])
    assert np.array_equal(both.series[1], alone.series[0])  # padding to the larger network changes nothing
    assert np.array_equal(both.series[0], both.series[2])


def test_evaluate_replays_a_tennlab_network(tmp_path):
    out = tmp_path / "ev.json"  # the authors' network, by its short name (it ships with the package)
    r = run_cli(["genome=authors_mill_7node", "spawns=1..3", "controller.pre=5",
                 f"output={out}"], cwd=tmp_path, module="swarmlab.tools.evaluate")
    assert r.returncode == 0, r.stderr
    ev = json.loads(out.read_text())
    assert ev["controller"] == "snn" and ev["seeds"] == [1, 2, 3] and min(ev["scores"]) > 0.95


def test_malformed_network_one_line(tmp_path, shared_data):
    data = json.loads((shared_data / "networks" / "authors_mill_7node.json").read_text())
    data["Edges"][0]["to"] = 99
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    r = run_cli([f"genome={bad}", "spawns=1..2"], cwd=tmp_path, module="swarmlab.tools.evaluate")
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode != 0 and len(lines) == 1 and "bad.json" in lines[0] and "99" in lines[0]


@pytest.mark.parametrize("pre", [3, 5])
def test_episode_equals_caspyan_driven_episode(seven, pre):
    pytest.importorskip("casPYan")
    from oracles import caspyan_episode

    ep, _ = episode_for(["controller=snn", f"controller.pre={pre}", "world.ticks=150", "fitness.window=100"])
    ours = ep.run([seven], spawn_seeds=[2]).scores[0, 0]
    _, theirs = caspyan_episode(ep, seven, pre, seed=2)
    assert ours == theirs


def test_encoding_per_reading_value_equals_encoding_per_agent(seven):
    """`act` encodes once per reading value when the sensor has few values and agent by agent
    otherwise (misc[6] = n_values): the controls are the same, tick for tick, and a reading
    outside the sensor's values fails the same way on both paths."""
    from swarmlab.components.controllers import snn
    from swarmlab.components.decoders import decode
    from swarmlab.components.encoders import encode

    ep, _ = episode_for(["controller=snn"])
    act = snn.make_act(encode, decode)
    table = ep.controller.kernel_params([seven])
    misc = table[-1].copy()
    misc[6] = snn.TABLE_VALUES + 1  # as for a sensor of more values: agent by agent
    per_agent = (*table[:-1], misc)
    n = 13
    states = [snn.init(p, 0, n) for p in (table, per_agent)]
    controls = [(np.zeros(n), np.zeros(n)) for _ in range(2)]
    rng = np.random.default_rng(2)
    moving = 0
    for _ in range(150):
        reading = (rng.random(n) < 0.4).astype(np.int64)
        for p, st, (v, w) in zip((table, per_agent), states, controls):
            act(p, st, 0, reading, v, w, n)
        np.testing.assert_array_equal(controls[0][0], controls[1][0])
        np.testing.assert_array_equal(controls[0][1], controls[1][1])
        moving += int(np.count_nonzero(controls[0][1]))
    assert moving > 0
    bad = np.zeros(n, np.int64)
    bad[3] = 2  # the binary cone's onehot encoder has inputs 0 and 1
    for p, st, (v, w) in zip((table, per_agent), states, controls):
        with pytest.raises(IndexError):
            act(p, st, 0, bad, v, w, n)
