"""A spiking neural network on every robot (the paper's SNN controller).

Per tick and agent: the chosen encoder turns the previous tick's sensor reading into
input spikes, the Caspian processor runs `pre` cycles and then the decoder's counting
window, and the chosen decoder turns the output counts of that last run into (v, w).
Each agent keeps its own processor state for the whole episode (never cleared); all agents'
copies of the network advance together, cycle by cycle (`swarmlab.snn.lockstep`).
The encoder's `encode` and the decoder's `decode` are compiled into `act` by
`make_act(encode, decode)`, so plugin encoders and decoders run in the same kernel. `encode`
runs once per reading value and tick (a deterministic function of the reading), and each of
its spikes is scheduled for all the agents with that reading at once (`lockstep_table_spikes`).

Genome: a `swarmlab.snn.network.Network` (TENNlab network JSON on disk). A population
of networks is packed into padded arrays (`compile_networks`) and runs inside the same
compiled batch episode as the symbolic controller; the episode simulates each network's
live part (`Network.live_graph`: the neurons and synapses on some input-to-output path).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from swarmlab.core.borrow import NOALIAS
from swarmlab.core.contracts import Controller
from swarmlab.core.errors import ConfigError, check
from swarmlab.core.registry import controllers
from swarmlab.snn.network import CASPIAN_PAPER_PARAMS, CaspianParams, Network, NetworkFormatError
from swarmlab.snn.lockstep import (FIXED_LANES, MAX_IN_DEGREE, MAX_IN_WEIGHT, in_bounds, lockstep_cycles,
                                   lockstep_spikes, lockstep_table_spikes, new_lockstep)
from swarmlab.snn.processor import NetArrays, compile_networks

# rough cost of the compiled network, for the preflight estimate: seconds per agent per neuron-cycle
NEURON_CYCLE_SECONDS = 2e-9


@dataclass
class SNNConfig:
    name: str = "snn"
    pre: int = 3  # cycles run before the counting window (the paper's text: 3; authors' later code: 5)
    x86_wrap: bool = False  # emulate Caspian C++'s mod-32 leak shift on long idle gaps

    def __post_init__(self) -> None:
        check(0 <= self.pre <= 10**6, "controller.pre", "a number of cycles in [0, 1000000]", self.pre)


@controllers.register("snn", SNNConfig)
class SNNController(Controller):
    kernel_module = "swarmlab.components.controllers.snn"
    genome_kind = "network"
    uses_codec = True
    lanes = FIXED_LANES  # agents advanced together: 16 episodes of 10, ~2.5x cheaper per agent-tick than 10 alone

    def __init__(self, cfg: SNNConfig, dynamics=None, sensor=None, encoder=None, decoder=None, **_):
        if encoder is None or decoder is None or dynamics is None or sensor is None:
            raise ConfigError("controller=snn: needs a dynamics, a sensor, an encoder and a decoder "
                              "(groups `dynamics`, `sensor`, `encoder`, `decoder`)")
        self.cfg = cfg
        self.encoder = encoder
        self.decoder = decoder
        self.v_max = dynamics.v_max
        self.w_max = dynamics.w_max
        self.n_values = int(sensor.n_values)
        self.params: CaspianParams = CASPIAN_PAPER_PARAMS
        self._codec_key: bytes | None = None  # genome_key's tail: misc, encoder and decoder parameters

    def template(self) -> Network:
        """The network template: only the encoder's input and the decoder's output neurons."""
        return Network.template(self.encoder.n_inputs, self.decoder.n_outputs, self.params)

    def example_genome(self) -> Network:
        return self.template()

    def check_network(self, net: Network, source: str = "network") -> None:
        if len(net.inputs) != self.encoder.n_inputs or len(net.outputs) != self.decoder.n_outputs:
            raise ConfigError(
                f"{source}: has {len(net.inputs)} inputs / {len(net.outputs)} outputs; the encoder and decoder "
                f"need {self.encoder.n_inputs} / {self.decoder.n_outputs}"
            )

    def kernel_params(self, genomes) -> tuple:
        # only the part of each network that can change an output's spikes (exact; Network.live_graph)
        nets = compile_networks(list(genomes), live_only=True)
        bad = [c for c in range(len(genomes)) if not in_bounds(nets, c)]
        if bad:
            raise ConfigError(f"network {bad[0]} of the batch: a neuron has more than {MAX_IN_DEGREE} incoming synapses or "
                              f"their |weights| sum above {MAX_IN_WEIGHT} (the processor's int32 event ring)")
        misc = np.array([self.cfg.pre, self.v_max, self.w_max, 1.0 if self.cfg.x86_wrap else 0.0,
                         self.encoder.max_spikes, self.decoder.window, self.n_values])
        # a flat tuple of arrays: numba's parallel loop cannot take nested / named tuples
        return (*nets, self.encoder.kernel_params(), self.decoder.kernel_params(), misc)

    def genome_key(self, genome: Network) -> bytes:
        """What `kernel_params([genome])` holds, read off the live graph without packing arrays:
        neurons by local index (ascending id), synapses in CSR order, input and output positions,
        and the codec's parameters (the same for every genome of a run)."""
        nodes, edges = genome.live_graph()
        ids = sorted(nodes)
        loc = {nid: k for k, nid in enumerate(ids)}
        leak_on = genome.params.leak_enable
        neurons = [(int(t), int(lk) if leak_on else -1, int(ad)) for t, lk, ad in (genome.nodes[i] for i in ids)]
        synapses = sorted((loc[a], loc[b], *(int(v) for v in genome.edges[(a, b)])) for a, b in edges)
        if self._codec_key is None:
            self._codec_key = b"|".join(np.ascontiguousarray(a).tobytes() for a in self.kernel_params([genome])[-3:])
        shape = (len(ids), len(synapses), len(genome.inputs), len(genome.outputs))
        return repr((shape, neurons, synapses, [loc[i] for i in genome.inputs],
                     [loc[o] for o in genome.outputs])).encode() + self._codec_key

    def genome_to_json(self, genome: Network) -> dict:
        return genome.to_dict()

    def genome_from_json(self, data: dict, source: str = "genome") -> Network:
        try:
            net = Network.from_dict(data, source=source)
        except NetworkFormatError as exc:
            raise ConfigError(str(exc)) from None
        self.check_network(net, source)
        return net

    def save_extra(self, genome: Network, run_dir: Path) -> list[Path]:
        path = Path(run_dir) / "best_network.json"
        genome.save(path)
        return [path]

    @classmethod
    def claims_file(cls, data) -> bool:
        return isinstance(data, dict) and "Nodes" in data  # a TENNlab network JSON

    def check_genome_data(self, data, source: str) -> None:
        if isinstance(data, dict) and "Nodes" in data:
            check_network_data(data, source, self.params)

    @classmethod
    def cost(cls, configs: dict, n_agents: int) -> dict:
        """A network of the optimiser's starting size, run for `pre` cycles and the decoder's window
        every tick; processor state with its delay ring per lane (a task advances up to `lanes`
        agents together)."""
        neurons = 6 + int(getattr(configs.get("optimizer"), "starting_nodes", 10)) * 4
        cycles = int(configs["controller"].pre) + int(getattr(configs.get("decoder"), "cycles", 10))
        lanes = max(n_agents, int(cls.lanes) // n_agents * n_agents)
        return {"task_bytes": (lanes + 15) // 16 * 16 * neurons * 300 * 4,  # int32 ring entries
                "genome_bytes": neurons * 64, "agent_tick_seconds": NEURON_CYCLE_SECONDS * neurons * cycles}

    def trace(self, genome: Network, readings):
        """The agent's network cycle by cycle under this controller's encoder and wrapper."""
        from swarmlab.snn.inspect import trace

        return trace(genome, readings, pre=self.cfg.pre, run_cycles=self.decoder.window, x86_wrap=self.cfg.x86_wrap,
                     encoder=self.encoder)


def check_network_data(data: dict, source: str, proc: CaspianParams = CASPIAN_PAPER_PARAMS) -> None:
    """A TENNlab network file's values within both the ranges it declares (Properties) and the
    processor's, before anything is clipped or run."""
    ranges = {"node": proc.node_ranges(), "edge": proc.edge_ranges()}
    assoc = data.get("Associated_Data")
    declared_proc = assoc.get("processor") if isinstance(assoc, dict) else None
    if isinstance(declared_proc, dict):
        try:
            declared = CaspianParams.from_dict(declared_proc)
        except (ValueError, TypeError) as exc:
            raise ConfigError(f"{source}: Associated_Data.processor: {exc}") from None
        for kind, got in (("node", declared.node_ranges()), ("edge", declared.edge_ranges())):
            for name, (lo, hi) in got.items():
                plo, phi = ranges[kind][name]
                if lo < plo or hi > phi:
                    raise ConfigError(f"{source}: Associated_Data.processor declares {kind} {name} range [{lo}, {hi}]; "
                                      f"the Caspian processor supports [{plo}, {phi}]")
    props = data.get("Properties")
    if not isinstance(props, dict):
        return  # the network loader names the malformed part
    for kind, key, items_key in (("node", "node_properties", "Nodes"), ("edge", "edge_properties", "Edges")):
        plist = props.get(key)
        if not isinstance(plist, list):
            return
        index = {}
        for p in plist:
            if not isinstance(p, dict) or p.get("name") not in ranges[kind]:
                continue
            name = p["name"]
            lo, hi = p.get("min_value"), p.get("max_value")
            plo, phi = ranges[kind][name]
            for what, v in (("min_value", lo), ("max_value", hi)):
                if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)):
                    raise ConfigError(f"{source}: Properties.{key} {name} {what}: expected a finite number, got {v!r}")
            if lo > hi or lo < plo or hi > phi:
                raise ConfigError(f"{source}: Properties.{key} {name} range [{lo:g}, {hi:g}] lies outside the "
                                  f"processor's range [{plo}, {phi}]")
            if isinstance(p.get("index"), int):
                index[p["index"]] = (name, lo, hi)
        items = data.get(items_key)
        if not isinstance(items, list):
            return
        for item in items:
            vals = item.get("values") if isinstance(item, dict) else None
            if not isinstance(vals, list):
                continue
            label = f"node {item.get('id')}" if kind == "node" else f"edge {item.get('from')}->{item.get('to')}"
            for i, v in enumerate(vals):
                if i not in index:
                    continue
                name, lo, hi = index[i]
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ConfigError(f"{source}: {label} {name}: expected a finite number, got {v!r}")
                if not lo <= v <= hi:
                    raise ConfigError(f"{source}: {label} {name} {v:g} outside the declared range [{lo:g}, {hi:g}]")


assert len(NetArrays._fields) == 14  # _unpack below spells the layout out


@njit(cache=True, inline="always")
def _unpack(p):
    nets = NetArrays(p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12], p[13])
    return nets, p[14], p[15], p[16]  # encoder, decoder, misc (literal indices: heterogeneous tuple)


# Readings of at most this many values are encoded once per value and tick, and each spike is
# scheduled for all agents with that reading in one vector loop (encoders are deterministic
# functions of (p, h), see docs/plugins.md); sensors with more values encode agent by agent.
TABLE_VALUES = 8


@njit(cache=True)
def init(p, c, n):
    nets, _, _, misc = _unpack(p)
    n_spikes = int(misc[4])
    n_out = nets.outputs.shape[1]
    rows = min(int(misc[6]), TABLE_VALUES)
    return (new_lockstep(nets, c, n), np.zeros((n_out, n), np.int64), np.zeros((n_out, n), np.int64),
            np.zeros((rows, n_spikes), np.int64), np.zeros((rows, n_spikes), np.int64),
            np.zeros((rows, n_spikes), np.int64), np.zeros(rows, np.int64))


def make_act(encode, decode):
    """The controller's compiled `act` over the chosen encoder's and decoder's compiled parts."""

    @njit(**NOALIAS)
    def act(p, st, c, reading, v, w, n):
        nets, enc, dec, misc = _unpack(p)
        state, counts, pre_counts, inputs, offsets, charges, ks = st
        pre = int(misc[0])
        v_max, w_max = misc[1], misc[2]
        x86 = misc[3] != 0.0
        window = int(misc[5])
        n_values = int(misc[6])
        if n_values <= TABLE_VALUES:
            for h in range(n_values):
                ks[h] = encode(enc, h, inputs[h], offsets[h], charges[h])
            lockstep_table_spikes(nets, c, state, reading, n, ks, inputs, offsets, charges)
        for a in range(n):  # readings the table does not hold (none from a sensor within its contract)
            if n_values > TABLE_VALUES or not 0 <= reading[a] < n_values:
                k = encode(enc, reading[a], inputs[0], offsets[0], charges[0])
                lockstep_spikes(nets, c, state, a, k, inputs[0], offsets[0], charges[0])
        # the robots' copies of the network advance together (swarmlab.snn.lockstep)
        lockstep_cycles(nets, c, state, pre, pre_counts, x86)
        lockstep_cycles(nets, c, state, window, counts, x86)
        for a in range(n):
            v[a], w[a] = decode(dec, counts[:, a], v_max, w_max)

    return act
