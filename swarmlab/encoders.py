"""Spike encoders: sensor reading -> input spikes for one tick of the SNN.

The paper's one-hot binning encoder: reading h in {0, 1} drives input neuron h with
charge 255 (value 1.0) at relative cycles 0 .. cycles-1 of the tick. The compiled SNN
controller reads `kernel_params()`: [n_inputs, cycles, charge].
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmlab.errors import check
from swarmlab.registry import encoders


@dataclass
class OneHotConfig:
    name: str = "onehot"
    cycles: int = 10  # input spikes at relative cycles 0 .. cycles-1
    value: float = 1.0  # spike value in [0, 1]; charge = int(value * 255)

    def __post_init__(self) -> None:
        check(1 <= self.cycles <= 256, "encoder.cycles", "an integer in [1, 256]", self.cycles)
        check(0 <= self.value <= 1, "encoder.value", "a spike value in [0, 1]", self.value)


@encoders.register("onehot", OneHotConfig)
class OneHotEncoder:
    n_inputs = 2  # one input neuron per sensor value

    def __init__(self, cfg: OneHotConfig, **_):
        self.cfg = cfg

    @property
    def charge(self) -> int:
        return int(self.cfg.value * 255)

    def kernel_params(self) -> np.ndarray:
        return np.array([self.n_inputs, self.cfg.cycles, self.charge], dtype=np.int64)
