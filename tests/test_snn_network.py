"""TENNlab network JSON: loading, round trip, validation, and the mutating helpers."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from swarmlab.snn.network import (
    CASPIAN_PAPER_PARAMS,
    NEXT_ID_KEY,
    CaspianParams,
    Network,
    NetworkFormatError,
)

DATA = Path(__file__).resolve().parents[1] / "swarmlab" / "data"  # shipped with the package
AUTHORS = sorted((DATA / "networks").glob("*.json"))
assert len(AUTHORS) == 2, f"the authors' networks are missing under {DATA / 'networks'}"


def _norm(d: dict) -> dict:
    """Order-free form: nodes by id, edges by (from, to), values as floats."""
    d = copy.deepcopy(d)
    d["Nodes"] = sorted(({"id": n["id"], "values": [float(v) for v in n["values"]]} for n in d["Nodes"]), key=lambda n: n["id"])
    d["Edges"] = sorted(
        ({"from": e["from"], "to": e["to"], "values": [float(v) for v in e["values"]]} for e in d["Edges"]),
        key=lambda e: (e["from"], e["to"]),
    )
    return d


# ---------------------------------------------------------------- the authors' files
@pytest.mark.parametrize("path", AUTHORS, ids=lambda p: p.name)
def test_load_and_round_trip(path, tmp_path):
    raw = json.loads(path.read_text())
    net = Network.load(path)
    assert net.num_neurons == len(raw["Nodes"]) and net.num_synapses == len(raw["Edges"])
    assert net.inputs == [0, 1] and net.outputs == [2, 3, 4, 5]
    assert all(isinstance(v, int) for vals in net.nodes.values() for v in vals)
    assert _norm(net.to_dict()) == _norm(raw)
    out = tmp_path / path.name
    net.save(out)
    assert _norm(json.loads(out.read_text())) == _norm(raw)
    assert list(tmp_path.iterdir()) == [out]  # no temporary file left behind
    assert Network.load(out).to_dict() == net.to_dict()


def test_values_are_mapped_through_property_index():
    """The JSON lists node properties sorted by name (Delay, Leak, Threshold) but values by index."""
    net = Network.load(DATA / "networks" / "authors_mill_7node.json")
    assert net.nodes[0] == [111, 2, 0]  # values [111.0, 2.0, 0.0] = [Threshold, Leak, Delay]
    assert net.edges[(1, 13)] == [85, 108]  # [Weight, Delay]
    assert net.threshold(13) == 52 and net.leak(13) == 0 and net.axon_delay(13) == 0
    assert net.hidden_ids == [13]
    assert net.next_id == 14


def test_paper_params_match_the_shipped_file():
    d = json.loads((DATA / "caspian_paper_params.json").read_text())
    assert CaspianParams.from_dict(d) == CASPIAN_PAPER_PARAMS
    assert CASPIAN_PAPER_PARAMS.to_dict() == d


# ---------------------------------------------------------------- template
def test_template_round_trips():
    net = Network.template(2, 4)
    assert net.inputs == [0, 1] and net.outputs == [2, 3, 4, 5] and net.num_synapses == 0
    assert net.hidden_ids == []
    d = net.to_dict()
    assert d["Associated_Data"]["processor"] == CASPIAN_PAPER_PARAMS.to_dict()
    names = [p["name"] for p in d["Properties"]["node_properties"]]
    assert names == sorted(names)
    again = Network.from_dict(json.loads(json.dumps(d)))
    assert again.to_dict() == d
    assert again.nodes == net.nodes


def test_params_from_dict_to_dict():
    p = CaspianParams.from_dict({"Max_Threshold": 63, "Leak_Enable": False})
    assert p.max_threshold == 63 and not p.leak_enable and p.min_weight == -127
    assert CaspianParams.from_dict(p.to_dict()) == p


@pytest.mark.parametrize("change, message", [
    ({"Max_Leak": 5}, "Max_Leak 5 above 4"),  # tau = 2**leak beyond the 16-entry leak table
    ({"Min_Leak": -2}, "Min_Leak -2 below -1"),
    ({"Min_Synapse_Delay": -3}, "Min_Synapse_Delay -3 below 0"),  # an event before it is sent
    ({"Min_Axon_Delay": -1}, "Min_Axon_Delay -1 below 0"),
    ({"Min_Weight": 10, "Max_Weight": 5}, "Min_Weight 10 > Max_Weight 5"),
])
def test_params_the_processor_cannot_simulate_are_refused(change, message, tmp_path):
    """A network file whose processor ranges leave what Caspian simulates is refused in one line
    naming the key (a leak of 5 or a negative delay used to run, with undefined results)."""
    with pytest.raises(ValueError, match=message):
        CaspianParams.from_dict(change)
    d = json.loads((DATA / "networks" / "authors_mill_7node.json").read_text())
    d["Associated_Data"]["processor"].update(change)
    path = tmp_path / "net.json"
    path.write_text(json.dumps(d))
    with pytest.raises(NetworkFormatError, match=f"net.json: Associated_Data.processor: .*{message}"):
        Network.load(path)
    CaspianParams.from_dict({"Min_Leak": -1, "Max_Leak": 4, "Min_Synapse_Delay": 0})  # the bounds themselves


# ---------------------------------------------------------------- mutating helpers
def test_ids_are_never_reused():
    net = Network.template(2, 4)
    a = net.add_node(10, -1, 0)
    b = net.add_node(20, 2, 0)
    assert (a, b) == (6, 7)
    net.remove_node(b)
    assert net.add_node(5, 0, 0) == 8
    net.remove_node(8)
    # The counter survives save / load even though the highest id is gone.
    again = Network.from_dict(net.to_dict())
    assert again.to_dict()["Associated_Data"][NEXT_ID_KEY] == 9
    assert again.add_node(1, 1, 0) == 9
    c = again.copy()
    assert c.add_node(1, 1, 0) == 10 and again.add_node(1, 1, 0) == 10  # copies count independently


def test_remove_node_removes_its_edges_and_keeps_io():
    net = Network.template(2, 4)
    h = net.add_node(10, -1, 0)
    net.add_edge(0, h, 50, 3)
    net.add_edge(h, 2, -20, 0)
    net.add_edge(h, h, 1, 0)
    net.add_edge(1, 3, 5, 5)
    assert net.num_synapses == 4 and net.num_neurons == 7
    net.remove_node(h)
    assert net.num_synapses == 1 and (1, 3) in net.edges
    for io in net.inputs + net.outputs:
        with pytest.raises(ValueError):
            net.remove_node(io)
    with pytest.raises(KeyError):
        net.remove_node(h)


def test_edges_duplicates_ranges():
    net = Network.template(2, 4)
    net.add_edge(0, 2, 1, 0)
    with pytest.raises(ValueError, match="already exists"):
        net.add_edge(0, 2, 5, 5)
    net.add_edge(2, 0, 1, 0)  # the reverse direction is a different edge
    net.add_edge(2, 2, 1, 0)  # self-loops are allowed
    with pytest.raises(KeyError):
        net.add_edge(0, 99, 1, 0)
    with pytest.raises(ValueError, match="outside"):
        net.add_edge(1, 2, 128, 0)
    with pytest.raises(ValueError, match="outside"):
        net.add_edge(1, 2, 1, 256)
    with pytest.raises(ValueError, match="outside"):
        net.add_node(128, 0, 0)
    with pytest.raises(ValueError, match="outside"):
        net.add_node(0, 5, 0)
    net.remove_edge(0, 2)
    assert (0, 2) not in net.edges
    with pytest.raises(KeyError):
        net.remove_edge(0, 2)


def test_copy_is_deep():
    net = Network.template(2, 4)
    net.add_edge(0, 2, 1, 0)
    c = net.copy()
    c.nodes[0][0] = 99
    c.edges[(0, 2)][0] = 99
    c.add_node(1, 1, 0)
    c.associated_data["label"] = "x"
    assert net.nodes[0][0] == 0 and net.edges[(0, 2)][0] == 1 and net.num_neurons == 6
    assert net.associated_data["label"] is None


# ---------------------------------------------------------------- malformed files
def _good() -> dict:
    net = Network.template(2, 4)
    h = net.add_node(10, 1, 0)
    net.add_edge(0, h, 50, 3)
    net.add_edge(h, 2, -20, 0)
    return json.loads(json.dumps(net.to_dict()))


def _drop(key):
    def f(d):
        del d[key]
    return f


MALFORMED = {
    "missing Nodes": (_drop("Nodes"), "missing top-level key 'Nodes'"),
    "missing Properties": (_drop("Properties"), "missing top-level key 'Properties'"),
    "missing Outputs": (_drop("Outputs"), "missing top-level key 'Outputs'"),
    "node values count": (lambda d: d["Nodes"][0]["values"].pop(), "node 0 has 2 values, properties define 3"),
    "edge values count": (lambda d: d["Edges"][0]["values"].append(1.0), "edge 0->6 has 3 values, properties define 2"),
    "edge to unknown": (lambda d: d["Edges"][1].update(to=99), "edge 6->99 targets unknown node 99"),
    "edge from unknown": (lambda d: d["Edges"][1].update({"from": 42}), "edge 42->2 starts at unknown node 42"),
    "input not a node": (lambda d: d["Inputs"].__setitem__(1, 77), "Inputs[1] id 77 is not a node"),
    "output not a node": (lambda d: d["Outputs"].append(55), "Outputs[4] id 55 is not a node"),
    "threshold range": (lambda d: d["Nodes"][6]["values"].__setitem__(0, 128.0), "node 6 Threshold 128 outside processor range [0, 127]"),
    "leak range": (lambda d: d["Nodes"][6]["values"].__setitem__(1, 5.0), "node 6 Leak 5 outside processor range [-1, 4]"),
    "axon delay range": (lambda d: d["Nodes"][6]["values"].__setitem__(2, 1.0), "node 6 Delay 1 outside processor range [0, 0]"),
    "weight range": (lambda d: d["Edges"][0]["values"].__setitem__(0, -128.0), "edge 0->6 Weight -128 outside processor range [-127, 127]"),
    "synapse delay range": (lambda d: d["Edges"][0]["values"].__setitem__(1, 256.0), "edge 0->6 Delay 256 outside processor range [0, 255]"),
    "range from own processor params": (
        lambda d: d["Associated_Data"]["processor"].update(Max_Weight=40),
        "edge 0->6 Weight 50 outside processor range [-127, 40]",
    ),
    "duplicate node": (lambda d: d["Nodes"].append(copy.deepcopy(d["Nodes"][3])), "duplicate node id 3"),
    "duplicate edge": (lambda d: d["Edges"].append(copy.deepcopy(d["Edges"][0])), "duplicate edge 0->6"),
    "non-integer value": (lambda d: d["Nodes"][2]["values"].__setitem__(0, 3.5), "node 2 Threshold must be an integer, got 3.5"),
    "non-integer id": (lambda d: d["Nodes"][2].update(id="two"), "node entry 2 id must be an integer, got 'two'"),
    "unknown property set": (
        lambda d: d["Properties"]["node_properties"][0].update(name="Tau"),
        "Properties.node_properties names",
    ),
}


@pytest.mark.parametrize("case", list(MALFORMED), ids=list(MALFORMED))
def test_malformed_file_names_file_and_problem(case, tmp_path):
    mutate, problem = MALFORMED[case]
    d = _good()
    mutate(d)
    path = tmp_path / "authors.json"
    path.write_text(json.dumps(d, indent=2))
    with pytest.raises(NetworkFormatError) as e:
        Network.load(path)
    msg = str(e.value)
    assert "\n" not in msg
    assert msg.startswith("authors.json: ")
    assert problem in msg, msg
    assert isinstance(e.value, ValueError)


def test_invalid_json(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"Nodes": [1, 2,,]}\n')
    with pytest.raises(NetworkFormatError, match=r"^broken\.json: invalid JSON at line 1 column \d+: ") as e:
        Network.load(path)
    assert "\n" not in str(e.value)


def test_from_dict_names_its_source():
    d = _good()
    d["Edges"][1]["to"] = 99
    with pytest.raises(NetworkFormatError, match=r"^mine: edge 6->99 targets unknown node 99$"):
        Network.from_dict(d, source="mine")
