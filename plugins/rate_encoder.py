"""A rate encoder: one input neuron, the reading coded as a spike count.

Reading h in {0, 1} (a binary sensor) becomes `spikes[h]` spikes of charge 255 into the
single input neuron, spread evenly over the first `cycles` cycles of the tick. The SNN
then has one input instead of the one-hot encoder's two.

    python -m swarmlab controller=snn optimizer=eons encoder=rate_code encoder.spikes=[2,8]
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from swarmlab.core.contracts import Encoder
from swarmlab.core.errors import check
from swarmlab.core.registry import encoders
from swarmlab.snn.processor import MAX_INPUT_OFFSET


@dataclass
class RateCodeConfig:
    name: str = "rate_code"
    spikes: list[int] = field(default_factory=lambda: [0, 10])  # spike count for reading 0, 1, ...
    cycles: int = 10  # spikes spread over relative cycles 0 .. cycles-1

    def __post_init__(self) -> None:
        check(1 <= self.cycles <= MAX_INPUT_OFFSET + 1, "encoder.cycles", f"an integer in [1, {MAX_INPUT_OFFSET + 1}]",
              self.cycles)
        check(len(self.spikes) >= 2 and all(0 <= s <= self.cycles for s in self.spikes), "encoder.spikes",
              f"a count in [0, encoder.cycles = {self.cycles}] per reading (at least 2)", list(self.spikes))


@encoders.register("rate_code", RateCodeConfig)
class RateCode(Encoder):
    kernel_module = __name__
    n_inputs = 1

    def __init__(self, cfg: RateCodeConfig, sensor=None, **_):
        self.cfg = cfg
        if sensor is not None:
            check(len(cfg.spikes) >= sensor.n_values, "encoder.spikes",
                  f"a count for each of the sensor's {sensor.n_values} readings", list(cfg.spikes))
        self.max_spikes = max(cfg.spikes)

    def kernel_params(self) -> np.ndarray:
        return np.array([self.cfg.cycles, *self.cfg.spikes], dtype=np.int64)

    def input_labels(self) -> list[str]:
        return [f"in0 ({'/'.join(str(s) for s in self.cfg.spikes)} spikes)"]  # per reading 0, 1, ...


@njit(cache=True)
def encode(p, h, inputs, offsets, charges):
    cycles = p[0]
    k = p[1 + h]
    for s in range(k):
        inputs[s] = 0
        offsets[s] = (s * cycles) // k  # evenly spread, first at cycle 0
        charges[s] = 255
    return k
