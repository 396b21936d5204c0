"""TENNlab network JSON model for the Caspian processor.

A network is a set of neurons (nodes) keyed by their TENNlab id, each with a
threshold, a leak exponent and an axon delay, and a set of synapses (edges)
keyed by ``(from, to)``, each with a weight and a delay.  ``inputs`` and
``outputs`` are lists of node ids; the list position is the input / output
index.  ``Properties``, ``Network_Values`` and ``Associated_Data`` are kept
verbatim so a loaded file saves back unchanged.

Node ids need not be contiguous.  New neurons get fresh ids (max id ever used
+ 1); ids are never reused, also across save / load (see ``NEXT_ID_KEY``).
"""

from __future__ import annotations

import copy as _copy
import json
import math
import os
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

__all__ = [
    "CASPIAN_PAPER_PARAMS",
    "CaspianParams",
    "Network",
    "NetworkFormatError",
    "NEXT_ID_KEY",
]

# Associated_Data key holding the id counter when it runs ahead of max id + 1
# (after the highest-id neuron was removed), so saved networks never reuse ids.
NEXT_ID_KEY = "next_node_id"

_INT_TYPE = 73  # TENNlab property type 'I'
_REQUIRED_KEYS = ("Properties", "Nodes", "Edges", "Inputs", "Outputs")
_NODE_NAMES = ("Threshold", "Leak", "Delay")
_EDGE_NAMES = ("Weight", "Delay")


class NetworkFormatError(ValueError):
    """A malformed network file; the message is one line: ``<source>: <problem>``."""

    def __init__(self, source: str, problem: str):
        self.source = source
        self.problem = " ".join(str(problem).split())  # keep it on one line
        super().__init__(f"{source}: {self.problem}")


# JSON name of each CaspianParams field.
_PARAM_JSON = {
    "leak_enable": "Leak_Enable",
    "min_threshold": "Min_Threshold",
    "max_threshold": "Max_Threshold",
    "min_leak": "Min_Leak",
    "max_leak": "Max_Leak",
    "min_axon_delay": "Min_Axon_Delay",
    "max_axon_delay": "Max_Axon_Delay",
    "min_synapse_delay": "Min_Synapse_Delay",
    "max_synapse_delay": "Max_Synapse_Delay",
    "min_weight": "Min_Weight",
    "max_weight": "Max_Weight",
}


@dataclass(frozen=True)
class CaspianParams:
    """Caspian processor configuration (ranges are inclusive integers)."""

    leak_enable: bool = True
    min_threshold: int = 0
    max_threshold: int = 127
    min_leak: int = -1
    max_leak: int = 4
    min_axon_delay: int = 0
    max_axon_delay: int = 0
    min_synapse_delay: int = 0
    max_synapse_delay: int = 255
    min_weight: int = -127
    max_weight: int = 127

    def __post_init__(self) -> None:
        # what the processor simulates: tau = 2**leak from the 16-entry leak table (leak -1: none),
        # and events that arrive after they are sent
        bounds = {"leak": (-1, 4), "axon_delay": (0, None), "synapse_delay": (0, None)}
        for name in ("threshold", "leak", "axon_delay", "synapse_delay", "weight"):
            lo, hi = getattr(self, f"min_{name}"), getattr(self, f"max_{name}")
            key_lo, key_hi = _PARAM_JSON[f"min_{name}"], _PARAM_JSON[f"max_{name}"]
            if lo > hi:
                raise ValueError(f"processor parameters {key_lo} {lo} > {key_hi} {hi}")
            floor, ceiling = bounds.get(name, (None, None))
            if floor is not None and lo < floor:
                raise ValueError(f"processor parameter {key_lo} {lo} below {floor}, the least Caspian supports")
            if ceiling is not None and hi > ceiling:
                raise ValueError(f"processor parameter {key_hi} {hi} above {ceiling}, the most Caspian supports")

    @classmethod
    def from_dict(cls, d: dict) -> "CaspianParams":
        """Build from TENNlab names (``Max_Threshold`` ...); missing keys take the paper's values."""
        kw: dict[str, Any] = {}
        for f in fields(cls):
            key = _PARAM_JSON[f.name]
            if key not in d:
                continue
            v = d[key]
            if f.name == "leak_enable":
                kw[f.name] = bool(v)
            else:
                if isinstance(v, bool) or not isinstance(v, (int, float)) or v != int(v):
                    raise ValueError(f"processor parameter {key} must be an integer, got {v!r}")
                kw[f.name] = int(v)
        return cls(**kw)

    def to_dict(self) -> dict:
        """TENNlab names, as in ``caspian_paper_params.json``."""
        return {_PARAM_JSON[f.name]: getattr(self, f.name) for f in fields(self)}

    def node_ranges(self) -> dict[str, tuple[int, int]]:
        return {
            "Threshold": (self.min_threshold, self.max_threshold),
            "Leak": (self.min_leak, self.max_leak),
            "Delay": (self.min_axon_delay, self.max_axon_delay),
        }

    def edge_ranges(self) -> dict[str, tuple[int, int]]:
        return {
            "Weight": (self.min_weight, self.max_weight),
            "Delay": (self.min_synapse_delay, self.max_synapse_delay),
        }


CASPIAN_PAPER_PARAMS = CaspianParams()


def _properties_from_params(params: CaspianParams) -> dict:
    """A TENNlab Properties block for Caspian (entries sorted by name, as TENNlab writes them)."""

    def prop(name, index, lo, hi):
        return {
            "index": index,
            "max_value": float(hi),
            "min_value": float(lo),
            "name": name,
            "size": 1,
            "type": _INT_TYPE,
        }

    nr, er = params.node_ranges(), params.edge_ranges()
    node_props = [prop(n, _NODE_NAMES.index(n), *nr[n]) for n in sorted(_NODE_NAMES)]
    edge_props = [prop(n, _EDGE_NAMES.index(n), *er[n]) for n in sorted(_EDGE_NAMES)]
    return {"edge_properties": edge_props, "network_properties": [], "node_properties": node_props}


def _as_int(src: str, what: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v != int(v):
        raise NetworkFormatError(src, f"{what} must be an integer, got {v!r}")
    return int(v)


class Network:
    """A Caspian network: neurons ``{id: [threshold, leak, delay]}``, synapses ``{(from, to): [weight, delay]}``."""

    def __init__(self, params: CaspianParams = CASPIAN_PAPER_PARAMS, source: str = "<network>"):
        self.nodes: dict[int, list[int]] = {}  # id -> [threshold, leak, axon delay]
        self.edges: dict[tuple[int, int], list[int]] = {}  # (from, to) -> [weight, delay]
        self.inputs: list[int] = []
        self.outputs: list[int] = []
        self.properties: dict = _properties_from_params(params)
        self.network_values: list = []
        self.associated_data: dict = {"processor": params.to_dict()}
        self.params = params
        self.source = source
        self.next_id = 0

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(cls, path: str | os.PathLike) -> "Network":
        path = Path(path)
        src = path.name
        try:
            text = path.read_text()
        except OSError as e:
            raise NetworkFormatError(src, f"cannot read file ({e.strerror})") from e
        try:
            d = json.loads(text)
        except json.JSONDecodeError as e:
            raise NetworkFormatError(src, f"invalid JSON at line {e.lineno} column {e.colno}: {e.msg}") from e
        return cls.from_dict(d, source=src)

    @classmethod
    def from_dict(cls, d: Any, source: str = "<dict>") -> "Network":
        src = source
        if not isinstance(d, dict):
            raise NetworkFormatError(src, f"top level must be a JSON object, got {type(d).__name__}")
        for key in _REQUIRED_KEYS:
            if key not in d:
                raise NetworkFormatError(src, f"missing top-level key '{key}'")

        assoc = d.get("Associated_Data", {})
        if not isinstance(assoc, dict):
            raise NetworkFormatError(src, "Associated_Data must be an object")
        proc = assoc.get("processor")
        try:
            params = CaspianParams.from_dict(proc) if isinstance(proc, dict) else CASPIAN_PAPER_PARAMS
        except ValueError as e:
            raise NetworkFormatError(src, f"Associated_Data.processor: {e}") from e

        props = d["Properties"]
        if not isinstance(props, dict):
            raise NetworkFormatError(src, "Properties must be an object")
        node_idx = cls._property_index(src, props, "node_properties", _NODE_NAMES)
        edge_idx = cls._property_index(src, props, "edge_properties", _EDGE_NAMES)
        n_node_vals, n_edge_vals = len(node_idx), len(edge_idx)
        node_rng, edge_rng = params.node_ranges(), params.edge_ranges()

        net = cls(params=params, source=src)
        net.properties = _copy.deepcopy(props)
        net.network_values = _copy.deepcopy(d.get("Network_Values", []))
        net.associated_data = _copy.deepcopy(assoc)

        if not isinstance(d["Nodes"], list):
            raise NetworkFormatError(src, "Nodes must be a list")
        for k, node in enumerate(d["Nodes"]):
            if not isinstance(node, dict) or "id" not in node or "values" not in node:
                raise NetworkFormatError(src, f"node entry {k} needs 'id' and 'values'")
            nid = _as_int(src, f"node entry {k} id", node["id"])
            vals = node["values"]
            if not isinstance(vals, list) or len(vals) != n_node_vals:
                n = len(vals) if isinstance(vals, list) else "non-list"
                raise NetworkFormatError(src, f"node {nid} has {n} values, properties define {n_node_vals}")
            if nid in net.nodes:
                raise NetworkFormatError(src, f"duplicate node id {nid}")
            out = []
            for name in _NODE_NAMES:
                v = _as_int(src, f"node {nid} {name}", vals[node_idx[name]])
                lo, hi = node_rng[name]
                if not lo <= v <= hi:
                    raise NetworkFormatError(src, f"node {nid} {name} {v} outside processor range [{lo}, {hi}]")
                out.append(v)
            net.nodes[nid] = out

        if not isinstance(d["Edges"], list):
            raise NetworkFormatError(src, "Edges must be a list")
        for k, edge in enumerate(d["Edges"]):
            if not isinstance(edge, dict) or not all(x in edge for x in ("from", "to", "values")):
                raise NetworkFormatError(src, f"edge entry {k} needs 'from', 'to' and 'values'")
            a = _as_int(src, f"edge entry {k} 'from'", edge["from"])
            b = _as_int(src, f"edge entry {k} 'to'", edge["to"])
            vals = edge["values"]
            if not isinstance(vals, list) or len(vals) != n_edge_vals:
                n = len(vals) if isinstance(vals, list) else "non-list"
                raise NetworkFormatError(src, f"edge {a}->{b} has {n} values, properties define {n_edge_vals}")
            if a not in net.nodes:
                raise NetworkFormatError(src, f"edge {a}->{b} starts at unknown node {a}")
            if b not in net.nodes:
                raise NetworkFormatError(src, f"edge {a}->{b} targets unknown node {b}")
            if (a, b) in net.edges:
                raise NetworkFormatError(src, f"duplicate edge {a}->{b}")
            out = []
            for name in _EDGE_NAMES:
                v = _as_int(src, f"edge {a}->{b} {name}", vals[edge_idx[name]])
                lo, hi = edge_rng[name]
                if not lo <= v <= hi:
                    raise NetworkFormatError(src, f"edge {a}->{b} {name} {v} outside processor range [{lo}, {hi}]")
                out.append(v)
            net.edges[(a, b)] = out

        for key, attr in (("Inputs", "inputs"), ("Outputs", "outputs")):
            ids = d[key]
            if not isinstance(ids, list):
                raise NetworkFormatError(src, f"{key} must be a list")
            lst = []
            for k, i in enumerate(ids):
                nid = _as_int(src, f"{key}[{k}]", i)
                if nid not in net.nodes:
                    raise NetworkFormatError(src, f"{key}[{k}] id {nid} is not a node")
                if nid in lst:
                    raise NetworkFormatError(src, f"{key} lists node {nid} twice")
                lst.append(nid)
            setattr(net, attr, lst)

        stored_next = assoc.get(NEXT_ID_KEY, 0)
        stored_next = _as_int(src, f"Associated_Data.{NEXT_ID_KEY}", stored_next)
        net.next_id = max(stored_next, max(net.nodes, default=-1) + 1)
        return net

    @staticmethod
    def _property_index(src: str, props: dict, key: str, names: tuple[str, ...]) -> dict[str, int]:
        """Map each Caspian property name to its position in ``values`` (through ``index``)."""
        plist = props.get(key)
        if not isinstance(plist, list):
            raise NetworkFormatError(src, f"Properties.{key} missing or not a list")
        idx: dict[str, int] = {}
        for p in plist:
            if not isinstance(p, dict) or "name" not in p or "index" not in p:
                raise NetworkFormatError(src, f"Properties.{key} entry needs 'name' and 'index'")
            if int(p.get("size", 1)) != 1:
                raise NetworkFormatError(src, f"Properties.{key} {p['name']} has size {p['size']}, expected 1")
            idx[p["name"]] = _as_int(src, f"Properties.{key} {p['name']} index", p["index"])
        if set(idx) != set(names):
            raise NetworkFormatError(
                src, f"Properties.{key} names {sorted(idx)} are not the Caspian set {sorted(names)}"
            )
        if sorted(idx.values()) != list(range(len(names))):
            raise NetworkFormatError(src, f"Properties.{key} indices {sorted(idx.values())} are not 0..{len(names) - 1}")
        return idx

    # ------------------------------------------------------------------ saving
    def to_dict(self) -> dict:
        node_idx = self._property_index(self.source, self.properties, "node_properties", _NODE_NAMES)
        edge_idx = self._property_index(self.source, self.properties, "edge_properties", _EDGE_NAMES)

        def values(v, names, idx):
            out = [0.0] * len(names)
            for name, x in zip(names, v):
                out[idx[name]] = float(x)  # TENNlab stores integers as floats
            return out

        assoc = _copy.deepcopy(self.associated_data)
        if NEXT_ID_KEY in assoc or self.next_id > max(self.nodes, default=-1) + 1:
            assoc[NEXT_ID_KEY] = self.next_id
        return {
            "Associated_Data": assoc,
            "Edges": [
                {"from": a, "to": b, "values": values(v, _EDGE_NAMES, edge_idx)} for (a, b), v in self.edges.items()
            ],
            "Inputs": list(self.inputs),
            "Network_Values": _copy.deepcopy(self.network_values),
            "Nodes": [{"id": i, "values": values(v, _NODE_NAMES, node_idx)} for i, v in self.nodes.items()],
            "Outputs": list(self.outputs),
            "Properties": _copy.deepcopy(self.properties),
        }

    def save(self, path: str | os.PathLike) -> None:
        """Write JSON atomically (a reader never sees a half-written file), with the usual permissions."""
        from swarmlab.core.files import atomic_write_text

        atomic_write_text(Path(path), json.dumps(self.to_dict(), indent=2, sort_keys=True) + "\n")

    # ------------------------------------------------------------------ building
    @classmethod
    def template(
        cls,
        n_inputs: int = 2,
        n_outputs: int = 4,
        params: CaspianParams = CASPIAN_PAPER_PARAMS,
        threshold: int | None = None,
        leak: int | None = None,
        delay: int | None = None,
    ) -> "Network":
        """Only input (ids ``0..n_inputs-1``) and output neurons (the next ``n_outputs`` ids), no synapses.

        Defaults: the lowest threshold, no leak (-1) where the range allows it, the lowest axon delay.
        """
        net = cls(params=params, source="<template>")
        thr = params.min_threshold if threshold is None else threshold
        lk = leak if leak is not None else (-1 if params.min_leak <= -1 <= params.max_leak else params.min_leak)
        dl = params.min_axon_delay if delay is None else delay
        for _ in range(n_inputs):
            net.inputs.append(net.add_node(thr, lk, dl))
        for _ in range(n_outputs):
            net.outputs.append(net.add_node(thr, lk, dl))
        net.associated_data = {"application": {}, "label": None, "processor": params.to_dict()}
        return net

    def _check_range(self, what: str, name: str, v: int, rng: dict) -> int:
        if isinstance(v, bool) or int(v) != v:
            raise ValueError(f"{what} {name} must be an integer, got {v!r}")
        lo, hi = rng[name]
        if not lo <= v <= hi:
            raise ValueError(f"{what} {name} {v} outside processor range [{lo}, {hi}]")
        return int(v)

    def add_node(self, threshold: int, leak: int, delay: int = 0) -> int:
        """Add a bare neuron; returns its fresh id."""
        rng = self.params.node_ranges()
        vals = [
            self._check_range("node", "Threshold", threshold, rng),
            self._check_range("node", "Leak", leak, rng),
            self._check_range("node", "Delay", delay, rng),
        ]
        nid = self.next_id
        self.nodes[nid] = vals
        self.next_id = nid + 1
        return nid

    def remove_node(self, nid: int) -> None:
        """Remove a hidden neuron and every synapse touching it."""
        if nid not in self.nodes:
            raise KeyError(f"no node {nid}")
        if nid in self.inputs or nid in self.outputs:
            raise ValueError(f"node {nid} is an input or output neuron and cannot be removed")
        del self.nodes[nid]
        self.edges = {k: v for k, v in self.edges.items() if nid not in k}

    def add_edge(self, src: int, dst: int, weight: int, delay: int) -> None:
        if src not in self.nodes or dst not in self.nodes:
            raise KeyError(f"edge {src}->{dst} needs existing nodes")
        if (src, dst) in self.edges:
            raise ValueError(f"edge {src}->{dst} already exists")
        rng = self.params.edge_ranges()
        self.edges[(src, dst)] = [
            self._check_range("edge", "Weight", weight, rng),
            self._check_range("edge", "Delay", delay, rng),
        ]

    def remove_edge(self, src: int, dst: int) -> None:
        if (src, dst) not in self.edges:
            raise KeyError(f"no edge {src}->{dst}")
        del self.edges[(src, dst)]

    def copy(self) -> "Network":
        new = Network.__new__(Network)
        new.nodes = {k: list(v) for k, v in self.nodes.items()}
        new.edges = {k: list(v) for k, v in self.edges.items()}
        new.inputs = list(self.inputs)
        new.outputs = list(self.outputs)
        new.properties = _copy.deepcopy(self.properties)
        new.network_values = _copy.deepcopy(self.network_values)
        new.associated_data = _copy.deepcopy(self.associated_data)
        new.params = self.params
        new.source = self.source
        new.next_id = self.next_id
        return new

    def live_graph(self) -> tuple[set[int], list[tuple[int, int]]]:
        """The neurons and synapses that can change an output neuron's spikes: (neuron ids, synapses).

        Events start at the input neurons (spikes are applied only there) and travel along
        synapses, so a neuron no input reaches never has an event and never fires, and a neuron
        that reaches no output changes no output's charge. Kept: the neurons on some
        input-to-output path with the synapses between them, plus every input and output neuron.
        Simulated alone, they give the outputs the same spikes, cycle for cycle. Evolved networks
        carry such dead parts (EONS's add/remove mutations leave them); the episode simulates
        only the live part (`compile_networks(..., live_only=True)`)."""
        forward: dict[int, list[int]] = {}
        backward: dict[int, list[int]] = {}
        for a, b in self.edges:
            forward.setdefault(a, []).append(b)
            backward.setdefault(b, []).append(a)
        live = _reached(self.inputs, forward) & _reached(self.outputs, backward)
        return live | set(self.inputs) | set(self.outputs), [k for k in self.edges if k[0] in live and k[1] in live]

    def live_part(self) -> "Network":
        """A copy holding only `live_graph()`: the same spikes on every output neuron."""
        nodes, edges = self.live_graph()
        new = self.copy()
        new.nodes = {k: v for k, v in new.nodes.items() if k in nodes}
        new.edges = {k: new.edges[k] for k in edges}
        return new

    # ------------------------------------------------------------------ queries
    @property
    def num_neurons(self) -> int:
        return len(self.nodes)

    @property
    def num_synapses(self) -> int:
        return len(self.edges)

    @property
    def hidden_ids(self) -> list[int]:
        io = set(self.inputs) | set(self.outputs)
        return sorted(i for i in self.nodes if i not in io)

    def threshold(self, nid: int) -> int:
        return self.nodes[nid][0]

    def leak(self, nid: int) -> int:
        return self.nodes[nid][1]

    def axon_delay(self, nid: int) -> int:
        return self.nodes[nid][2]

    def __repr__(self) -> str:
        return (
            f"Network({self.source}: {self.num_neurons} neurons, {self.num_synapses} synapses, "
            f"inputs={self.inputs}, outputs={self.outputs})"
        )


def _reached(starts, graph: dict[int, list[int]]) -> set[int]:
    """The nodes reachable from `starts` (included) along `graph`'s arcs."""
    seen = set(starts)
    todo = list(seen)
    while todo:
        for nxt in graph.get(todo.pop(), ()):
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return seen
