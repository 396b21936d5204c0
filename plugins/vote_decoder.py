"""A voting decoder: each output neuron votes for one fixed action.

The output that fired most in the counting window picks its action (v, w) from
`actions` (fractions of v_max, w_max); ties go to the lower index, and a silent window
keeps the robot still. A discrete-action SNN, with as many outputs as actions.

    python -m swarmlab controller=snn optimizer=eons decoder=vote
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from swarmlab.core.contracts import Decoder
from swarmlab.core.errors import check, is_number
from swarmlab.core.registry import decoders


@dataclass
class VoteConfig:
    name: str = "vote"
    cycles: int = 10  # counting window
    # (v / v_max, w / w_max) per output: forward, forward-left, forward-right, spin left.
    # Typed list[Any]: OmegaConf does not convert the ints of a nested list ([[1, 0]]) to float.
    actions: list[Any] = field(default_factory=lambda: [[1.0, 0.0], [0.5, 1.0], [0.5, -1.0], [0.0, 1.0]])

    def __post_init__(self) -> None:
        check(self.cycles >= 1, "decoder.cycles", "a positive integer", self.cycles)
        check(len(self.actions) >= 1 and all(
            isinstance(a, (list, tuple)) and len(a) == 2 and all(is_number(x) and -1 <= x <= 1 for x in a)
            for a in self.actions), "decoder.actions", "pairs [v, w] of fractions in [-1, 1]", self.actions)
        self.actions = [[float(x) for x in a] for a in self.actions]


@decoders.register("vote", VoteConfig)
class Vote(Decoder):
    kernel_module = __name__

    def __init__(self, cfg: VoteConfig, **_):
        self.cfg = cfg
        self.n_outputs = len(cfg.actions)
        self.window = cfg.cycles

    def kernel_params(self) -> np.ndarray:
        return np.asarray(self.cfg.actions, dtype=np.float64).ravel()

    def output_labels(self) -> list[str]:
        return [f"out{o}: {v:+g}v {w:+g}w" for o, (v, w) in enumerate(self.cfg.actions)]  # its action


@njit(cache=True)
def decode(p, counts, v_max, w_max):
    best = 0
    for o in range(1, counts.shape[0]):
        if counts[o] > counts[best]:
            best = o
    if counts[best] == 0:
        return 0.0, 0.0
    return p[2 * best] * v_max, p[2 * best + 1] * w_max
