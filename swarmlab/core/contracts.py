"""What every group's component must provide: the written contract of each extension point.

A component is a class registered under a name with a config dataclass
(`@registry.<group>.register(name, Config)`). The builder (`swarmlab.core.assembly`) makes it
with `Class(cfg, **context)`:

- `cfg` is the group's typed dataclass instance, converted once from the whole composed config
  (`assembly.typed_config`): its values may interpolate any other group's (`window: ${world.ticks}`
  in a preset or on the command line, `dt: float = "${dynamics.dt}"` as a dataclass default) and
  arrive resolved and validated;
- the context of an episode component is every component built before it in the data path
  (world, dynamics, sensor, encoder, decoder, controller, fitness), by group name, each holding
  its own typed config as `.cfg` (a fitness may read `dynamics.cfg.dt`, or the contract's
  `dynamics.v_max`). A constructor gets the names it lists, all of them with `**kwargs`; a
  component reads another group through its context, never through raw config keys.

The context each group receives is listed below. The base classes here give the defaults;
a component may subclass them or provide the same attributes itself. `register` checks the
class attributes, and the compiled parts of the episode groups are checked once their module
has finished importing; a violation is refused in one line naming the component and the
missing part.

Compiled parts (plain `@njit` functions, defined in the component's `kernel_module`) and
their exact signatures, as the generated episode kernel calls them once per tick for all
n agents of one (candidate, spawn) episode. Arrays are float64 unless said otherwise;
`reading` is int64; `hx, hy` hold cos / sin of every heading (kept by the dynamics, so each
agent pays one sin / cos per tick):

    world.collide(p, x, y, n, sx, sy)              push overlapping bodies apart (sx, sy: scratch of n)
                                                   (a world with `stateful = True` also defines
                                                   world.init(p, n) -> state, any numba value, made
                                                   at the start of each episode; collide gets it as
                                                   a last argument, kept across the episode's ticks)
    dynamics.step(p, x, y, heading, hx, hy, v, w, n) move and turn; leave hx, hy = cos, sin(heading)
    sensor.sense(p, x, y, hx, hy, radius, n, reading, noise_key, tick)  write reading[i] in 0 .. n_values-1
                                                   (a sensor with `memory = k > 0` also gets a last
                                                   argument memory: int64[k n], -1 at the start of
                                                   each episode, kept across its ticks, the sensor's own;
                                                   a `stateful` sensor defines init(p, n) -> state as a
                                                   world does and gets the state as the last argument)
    controller.init(p, c, n) -> state              per-episode state of candidate c (any numba value)
    controller.act(p, state, c, reading, v, w, n)  write the controls v[i], w[i] from last tick's reading
    controller.make_act(encode, decode) -> act     instead of `act`, for controllers with `uses_codec`
    encoder.encode(p, h, inputs, offsets, charges) -> k   reading h -> k input spikes: input index,
                                                   cycle offset within the tick, charge (int64 arrays)
    decoder.decode(p, counts, v_max, w_max) -> (v, w)     output fire counts (int64) of the window -> controls
    fitness.tick(p, x, y, hx, hy, n, out)          write the tick's n_features numbers into out
    descriptor.tick(p, x, y, hx, hy, v, w, n, out) write the tick's n_features behaviour measures into out
                                                   (v, w: the controls the agents moved with this tick)

`p` is what the component's `kernel_params()` returns (controllers: `kernel_params(genomes)`,
a tuple of arrays indexed by the candidate c). The world's spawn runs once per spawn seed,
in Python, before the kernel: `spawn(seeds) -> (positions [S, N, 2], headings [S, N])`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import numpy as np


class Component:
    """Every component holds its validated config dataclass instance as `cfg`."""

    registry_name: ClassVar[str]
    Config: ClassVar[type]
    required: ClassVar[tuple[str, ...]] = ()  # class attributes / methods a component must have
    provides: ClassVar[tuple[str, ...]] = ()  # attributes a built component must have (checked at build)
    kernel_functions: ClassVar[tuple[str, ...]] = ()  # njit parts its kernel_module must define

    def __init__(self, cfg: Any, **context: Any):
        self.cfg = cfg


class KernelPart(Component):
    """A component with compiled parts in `kernel_module`, fed `kernel_params()`."""

    kernel_module: ClassVar[str]
    required = ("kernel_module",)

    def kernel_params(self) -> np.ndarray:
        return np.zeros(1)


class World(KernelPart):
    """Agent bodies, spawning, collisions. Context: none.
    Must set `n_agents`, `ticks` and `radius` (body radius, m); which spawns a run uses is `spawns.*`'s.
    `stateful`: the kernel module also defines `init(p, n) -> state` for `collide`."""

    required = ("kernel_module", "spawn")
    provides = ("n_agents", "ticks", "radius")
    stateful: bool = False
    kernel_functions = ("collide",)
    extent: float = 0.0  # how far (m) from the origin agents may start; preflight adds the dynamics' reach

    def spawn(self, seeds) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def preflight(self) -> None:
        """The world's own checks of its sizes, run before a job starts (`swarmlab.run.validate`),
        before its spawn is tried: a one-line `ConfigError` naming the field, e.g. more agents
        than fit in the spawn region. Default: none."""


class Dynamics(KernelPart):
    """Motion. Context: `world`. Must set `v_max` (m/s) and `w_max` (rad/s), the controls' ranges."""

    provides = ("v_max", "w_max")
    kernel_functions = ("step",)


class Sensor(KernelPart):
    """Sensing. Context: `world`, `dynamics`. Readings are integers 0 .. n_values - 1. `memory`: int64
    words per agent the episode keeps for `sense` across ticks (0: `sense` gets no memory).
    `stateful`: the kernel module also defines `init(p, n) -> state` for `sense`."""

    n_values: int = 2
    memory: int = 0
    stateful: bool = False
    kernel_functions = ("sense",)

    def regions(self, x: np.ndarray, y: np.ndarray, heading: np.ndarray) -> np.ndarray | None:
        """What each agent at (x, y) facing `heading` (rad) senses, as one polygon per agent,
        [n, k, 2] in m, drawn around the agents in the animation. Default: None (not drawn)."""
        return None


class Encoder(KernelPart):
    """Reading -> input spikes for one tick (SNN controllers). Context: `world`, `dynamics`, `sensor`.
    Must set `n_inputs` (input neurons) and `max_spikes` (most spikes one encode writes)."""

    provides = ("n_inputs", "max_spikes")
    kernel_functions = ("encode",)

    def spikes(self, h: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The input spikes of reading h, from Python: (inputs, offsets, charges), int64 arrays of
        one length, as the compiled `encode` writes them; what a traced network is fed
        (`swarmlab.snn.inspect.trace`, the animation's network panel). Default: `encode` itself."""
        from importlib import import_module

        encode = import_module(self.kernel_module).encode
        size = max(1, int(self.max_spikes))
        inputs, offsets, charges = (np.zeros(size, np.int64) for _ in range(3))
        k = int(encode(self.kernel_params(), int(h), inputs, offsets, charges))
        return inputs[:k].copy(), offsets[:k].copy(), charges[:k].copy()

    def input_labels(self) -> list[str]:
        """A label per input neuron, for the animation's network panel. Default: `in0`, `in1`, ..."""
        return [f"in{k}" for k in range(int(self.n_inputs))]


class Decoder(KernelPart):
    """Output fire counts -> controls (SNN controllers). Context: `world`, `dynamics`, `sensor`,
    `encoder`.
    Must set `n_outputs` (output neurons) and `window` (counting cycles per tick)."""

    provides = ("n_outputs", "window")
    kernel_functions = ("decode",)

    def decode_counts(self, counts, v_max: float, w_max: float) -> tuple[float, float]:
        """One tick's output counts -> (v, w), from Python. Default: the compiled `decode` itself."""
        from importlib import import_module

        decode = import_module(self.kernel_module).decode
        return decode(self.kernel_params(), np.asarray(counts, dtype=np.int64), v_max, w_max)

    def output_labels(self) -> list[str]:
        """A label per output neuron (what it does to the controls), for the animation's network
        panel. Default: `out0`, `out1`, ..."""
        return [f"out{o}" for o in range(int(self.n_outputs))]


class Controller(KernelPart):
    """Genome -> per-robot behaviour. Context: `world`, `dynamics`, `sensor`, `encoder`, `decoder`.

    `genome_kind` names what its genomes are ("vector", "network"); an optimiser of the same
    kind evolves them. With `uses_codec`, the kernel module defines `make_act(encode, decode)`
    and receives the chosen encoder's and decoder's compiled parts."""

    genome_kind: ClassVar[str]
    uses_codec: ClassVar[bool] = False
    # > n agents: `init` / `act` may get the agents of up to lanes // n episodes of one candidate
    # at once (side by side); only for controllers whose agents do not depend on each other
    lanes: ClassVar[int] = 1
    required = ("kernel_module", "genome_kind", "kernel_params", "example_genome", "genome_to_json",
                "genome_from_json")

    def kernel_params(self, genomes) -> tuple:
        raise NotImplementedError

    def example_genome(self) -> Any:
        raise NotImplementedError

    def genome_to_json(self, genome: Any) -> dict:
        raise NotImplementedError

    def genome_from_json(self, data: dict, source: str = "genome") -> Any:
        raise NotImplementedError

    def save_extra(self, genome: Any, run_dir: Path) -> list[Path]:
        """Write extra files for the best genome (an SNN's TENNlab network); returns their paths."""
        return []

    @classmethod
    def claims_file(cls, data: Any) -> bool:
        """Whether a genome file (parsed JSON) found outside a run directory is this controller's
        own format, so that the tools (evaluate, animate) pick this controller for it when no
        `controller=` is given. Default: False."""
        return False

    def check_genome_data(self, data: Any, source: str) -> None:
        """Checks of a genome file's parsed JSON before `genome_from_json` (which may clip or
        convert): types and the ranges the file or the controller declares; a one-line
        `ConfigError` naming `source` and the part. Default: none."""

    @classmethod
    def cost(cls, configs: dict, n_agents: int) -> dict:
        """This controller's part of an epoch's cost, for the preflight estimate
        (`swarmlab.run.validate.estimate`), from the run's group configs before anything is built:
        `task_bytes` (memory per episode task, on each core), `genome_bytes` (per genome of the
        population) and `agent_tick_seconds` (compiled work per agent and tick, one core).
        Default: none beyond the episode's own arrays and sensing."""
        return {"task_bytes": 0, "genome_bytes": 0, "agent_tick_seconds": 0.0}

    def trace(self, genome: Any, readings) -> Any:
        """What a network genome did inside one agent that acted on `readings` (one per tick), for
        the animation's network panel: a `swarmlab.snn.inspect.Trace` (every neuron's spikes
        and charges per cycle, the output counts per tick). Default: None (no trace)."""
        return None

    def genome_key(self, genome: Any) -> bytes:
        """Bytes equal for two genomes exactly when the kernel sees them alike (the score cache's
        key). Default: `kernel_params([genome])`, every array's dtype, shape and contents; a
        controller may give the same equality more cheaply."""
        parts = []
        for a in self.kernel_params([genome]):
            a = np.ascontiguousarray(a)
            parts.append(f"{a.dtype.str}{a.shape}".encode())
            parts.append(a.tobytes())
        return b"|".join(parts)


class Fitness(KernelPart):
    """Per-tick features and their reduction to a score (higher is better). Context: `world`,
    `dynamics`, `sensor`, `encoder`, `decoder`, `controller`. Must set `n_features`;
    `reduce(series [..., T, n_features]) -> scores [...]`."""

    feature_names: tuple[str, ...] = ()
    # the unit of each feature ("m", "diameters^2"; "" or missing: a plain number such as a
    # fraction): the episode figure draws the features of each unit on an axis of their own
    feature_units: tuple[str, ...] = ()
    thresholds: tuple[float, ...] = ()  # scores whose first epoch the report gives (epochs to reach)
    required = ("kernel_module", "reduce")
    provides = ("n_features",)
    kernel_functions = ("tick",)

    def reduce(self, series: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def first_tick(self, ticks: int) -> int:
        """The first tick whose features `reduce` reads (of `ticks`). An episode that is not
        recorded skips `tick` before it, and those rows of `series` stay 0. Default: every tick."""
        return 0

    @property
    def label(self) -> str:
        """The metric's name, for figures and reports."""
        return self.registry_name


class Descriptor(KernelPart):
    """Behaviour descriptors (what a swarm did, not how well): per-tick measures, computed in the
    same compiled episode as the fitness, and their reduction to a point of behaviour space.
    Context: `world`, `dynamics`, `sensor`, `encoder`, `decoder`, `controller`, `fitness`.
    Must set `n_features` (numbers `tick` writes per tick), `names` (one per descriptor
    dimension) and `ranges` ((low, high) per dimension: the bounds of a quality-diversity
    archive); `reduce(series [..., T, n_features]) -> descriptors [..., len(names)]`.
    `first_tick` as the fitness's: ticks before it are not measured unless recorded."""

    names: tuple[str, ...] = ()
    ranges: tuple[tuple[float, float], ...] = ()
    required = ("kernel_module", "reduce")
    provides = ("n_features", "names", "ranges")
    kernel_functions = ("tick",)

    def reduce(self, series: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def first_tick(self, ticks: int) -> int:
        return 0


class Optimizer(Component):
    """Ask / tell (pycma's protocol; higher fitness is better). Context: `controller` (its
    example genome and template), `seed`, `output_dir`. `state()` is a plain picklable value
    that `restore(state)` continues from bit for bit.

    An optimiser with `uses_descriptors = True` (quality diversity) is told the behaviour
    descriptors too: `tell(genomes, fitness, descriptors)`, descriptors [C, D] (the descriptor
    group's `reduce`, averaged over the epoch's training spawns).

    An optimiser may ask for more training spawns than the run's `spawns.*` give: after each
    `ask()` the loop reads `extra_spawns`, draws that many more spawns for the epoch from
    `spawns.train_pool` (as `spawns.per_epoch` does) and scores every candidate on them too;
    `max_extra_spawns`, the most it will ask for, lets the run check the pool before any
    compute. Both 0 by default (e.g. EONS-then-CMA-ES refines on more spawns than it explores on)."""

    genome_kind: ClassVar[str]
    uses_descriptors: ClassVar[bool] = False
    extra_spawns: int = 0
    max_extra_spawns: int = 0
    required = ("genome_kind", "ask", "tell", "stop", "best", "state", "restore")

    def ask(self) -> list:
        raise NotImplementedError

    def tell(self, genomes: list, fitness: np.ndarray) -> None:
        raise NotImplementedError

    def stop(self) -> str | None:
        """A reason to stop early, or None."""
        return None

    @classmethod
    def explain_stop(cls, reason: str) -> str:
        """A stop reason of `stop()` in plain words, for the result line ('' when it says itself)."""
        return ""

    @property
    def best(self) -> tuple[Any, float]:
        """(genome, fitness) of the best genome so far."""
        raise NotImplementedError

    def state(self) -> Any:
        raise NotImplementedError

    def restore(self, state: Any) -> None:
        raise NotImplementedError

    def epoch_stats(self) -> dict:
        """Extra numbers for the epoch's history line and metrics."""
        return {}


class Evaluator(Component):
    """Where the compiled batches run. Context: none. In a run, `evaluate` gets only the
    candidates the score cache (`swarmlab.run.spawns.ScoreCache`) has not scored yet."""

    required = ("evaluate",)

    def evaluate(self, episode, genomes, spawn_seeds=None, record=False):
        raise NotImplementedError

    @classmethod
    def check(cls, cfg: Any) -> None:
        """Quick checks of this evaluator's typed config before any directory or compute exists
        (`swarmlab.run.validate.preflight`; no network beyond a connect): a one-line ConfigError
        naming the field. Default: none."""

    @classmethod
    def capacity(cls, cfg: Any) -> dict | None:
        """Where the episodes run, for the preflight resource check (`swarmlab.run.validate.capacity`):
        `cores`, `task_memory` (bytes one chunk may use on a worker; absent: the machine that runs
        the loop), `on_host` (a pool on the machine that runs the loop) and `where` (words for the
        message). Default None: the machine (or launcher node) that runs the loop, all its cores."""
        return None

    def close(self) -> None:
        pass


class Reporter(Component):
    """One side effect of a run: history, progress, checkpoints, tracking, figures, test scoring,
    animation are each a reporter (neat-python's ReporterSet, Lightning's callbacks), so the
    experiment loop reads ask -> evaluate -> tell -> report and imports no renderer and no tracker.
    Context: none. `reporter` is a list-valued group: the default list is in conf/config.yaml;
    `+reporter=NAME` adds one, `~reporter.NAME` drops one, `reporter=[a,b]` picks exactly these.

    Every hook gets `run`, the experiment (`swarmlab.run.experiment.Experiment`): `cfg` (the
    composed config), `settings` (the typed run config, `SwarmlabConfig`), `configs` (every
    group's typed config), `run_dir`, `episode`, `evaluator`,
    `optimizer` (`optimizer.best`), `epoch`, `episodes`, `wall_seconds()`, `reporters` (the set),
    `publish(metrics, step)` (hands numbers to every reporter's `on_metrics`) and `artifacts()`
    (the run's files: its own and every reporter's `artifacts`).

    Hooks run in ascending `order`, ties in config order: history 10, progress 20, test 40,
    figures 60, animation 70, mlflow 90, checkpoint 100 (a checkpoint is written once every
    reporter has taken the epoch; plugins default to 50).
    """

    required = ("on_start", "on_epoch", "on_finish", "on_close")
    order: ClassVar[int] = 50

    @classmethod
    def check(cls, cfg: Any) -> None:
        """Quick checks of this reporter's typed config before any directory or compute exists
        (`swarmlab.run.validate.preflight`; no network beyond a connect): a one-line ConfigError
        naming the field. Default: none."""

    def on_start(self, run) -> None:
        """Before the first epoch (of this process: a resumed run starts again here)."""

    def on_epoch(self, run, record: dict) -> None:
        """After every epoch; `record` is the epoch's line of history.jsonl."""

    def on_flush(self, run) -> None:
        """Before a checkpoint is written: make what was reported so far durable."""

    def on_finish(self, run, summary: dict) -> None:
        """The run ended normally, before summary.json is written: add results to `summary`."""

    def on_close(self, run, status: str) -> None:
        """Always, last: status is FINISHED, FAILED or KILLED (summary.json exists when FINISHED)."""

    def on_metrics(self, run, metrics: dict, step: int) -> None:
        """Numbers another reporter published (e.g. the test scores)."""

    def artifacts(self, run) -> list[Path]:
        """Files of the run this reporter wrote (a tracking reporter archives them)."""
        return []

    def state(self) -> Any:
        """What a resume needs of this reporter (kept in the checkpoint; plain data)."""
        return None

    def restore(self, state: Any) -> None:
        """The value `state()` returned when the checkpoint was written."""


# The groups, in the order of the data path; written once, here.
CONTRACTS: dict[str, type[Component]] = {
    "world": World,
    "dynamics": Dynamics,
    "sensor": Sensor,
    "controller": Controller,
    "encoder": Encoder,
    "decoder": Decoder,
    "fitness": Fitness,
    "descriptor": Descriptor,
    "optimizer": Optimizer,
    "evaluator": Evaluator,
    "reporter": Reporter,
}


def violations(group: str, cls: type) -> list[str]:
    """What `cls` lacks of its group's class-level contract."""
    contract = CONTRACTS[group]
    missing = []
    for name in contract.required:
        attr = getattr(cls, name, None)
        if attr is None or (attr is getattr(contract, name, None) and _raises_not_implemented(attr)):
            missing.append(name)
    return missing


def _raises_not_implemented(fn) -> bool:
    code = getattr(fn, "__code__", None) or getattr(getattr(fn, "fget", None), "__code__", None)
    return code is not None and "NotImplementedError" in code.co_names


# the number of arguments of the compiled parts whose signature does not depend on the class
# (a world's or sensor's grows with its state and memory): checked when a plugin loads, before
# numba's typing error would name only the generated kernel
KERNEL_ARITY = {("fitness", "tick"): 7, ("descriptor", "tick"): 9, ("dynamics", "step"): 9, ("encoder", "encode"): 5,
                ("decoder", "decode"): 4, ("controller", "init"): 3, ("controller", "act"): 7}


def kernel_functions(group: str, cls: type) -> tuple[str, ...]:
    if group == "controller":
        return ("init", "make_act") if getattr(cls, "uses_codec", False) else ("init", "act")
    if group in ("world", "sensor") and getattr(cls, "stateful", False):
        return CONTRACTS[group].kernel_functions + ("init",)
    return CONTRACTS[group].kernel_functions
