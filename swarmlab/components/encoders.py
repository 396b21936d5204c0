"""Spike encoders: sensor reading -> input spikes for one tick of the SNN.

Compiled part: `encode(p, h, inputs, offsets, charges) -> k` writes k spikes (input
neuron index, cycle offset within the tick, integer charge 0..255) for reading h.

`onehot` is the paper's binning encoder: reading h in 0 .. n_values-1 drives input
neuron h with charge 255 (value 1.0) at relative cycles 0 .. cycles-1 of the tick, so a
binary sensor gives 2 inputs, a three-valued one 3.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from swarmlab.core.contracts import Encoder
from swarmlab.core.errors import check, check_finite
from swarmlab.core.registry import encoders
from swarmlab.snn.processor import MAX_INPUT_OFFSET


@dataclass
class OneHotConfig:
    name: str = "onehot"
    cycles: int = 10  # input spikes at relative cycles 0 .. cycles-1
    value: float = 1.0  # spike value in [0, 1]; charge = int(value * 255)

    def __post_init__(self) -> None:
        check(1 <= self.cycles <= MAX_INPUT_OFFSET + 1, "encoder.cycles", f"an integer in [1, {MAX_INPUT_OFFSET + 1}]",
              self.cycles)
        check_finite("encoder.value", self.value, "a spike value in [0, 1]", 0, 1)


@encoders.register("onehot", OneHotConfig)
class OneHotEncoder(Encoder):
    kernel_module = "swarmlab.components.encoders"

    def __init__(self, cfg: OneHotConfig, sensor=None, **_):
        self.cfg = cfg
        self.n_inputs = sensor.n_values if sensor is not None else 2  # one input neuron per reading
        self.max_spikes = cfg.cycles

    @property
    def charge(self) -> int:
        return int(self.cfg.value * 255)

    def kernel_params(self) -> np.ndarray:
        return np.array([self.cfg.cycles, self.charge], dtype=np.int64)

    def input_labels(self) -> list[str]:
        return [f"in{k} (h={k})" for k in range(self.n_inputs)]  # input k spikes while the reading is k


@njit(cache=True, inline="always")  # into the controller's act: no call, no reference counts
def encode(p, h, inputs, offsets, charges):
    cycles = p[0]
    for k in range(cycles):
        inputs[k] = h
        offsets[k] = k
        charges[k] = p[1]
    return cycles
