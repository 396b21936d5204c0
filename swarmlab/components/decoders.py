"""Spike decoders: output fire counts of the last run -> (v, w).

Compiled part: `decode(p, counts, v_max, w_max) -> (v, w)`, counts[o] = fires of output
o in the tick's counting window (`window` cycles).

`rate`: r_o = count_o / cycles in [0, 1]; v = sign_v * v_max * (r[v_pair[1]] - r[v_pair[0]]),
w = sign_w * w_max * (r[w_pair[1]] - r[w_pair[0]]) with 0-based outputs, as in the authors'
code (21 values each for 10 cycles).
`rate3`: the paper's 3-bin ablation. Binarisation rule: the pair difference
d = r1 - r0 in [-1, 1] is rounded to the nearest of `levels` equally spaced values in
[-1, 1], ties toward zero; levels = 3 gives v in {-v_max, 0, v_max} and
w in {-w_max, 0, w_max}, i.e. a pair moves only when one output out-fires the other by
more than half the window.
`kernel_params()`: [cycles, v0, v1, w0, w1, sign_v, sign_w, levels] (floats).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from swarmlab.core.contracts import Decoder
from swarmlab.core.errors import check
from swarmlab.core.registry import decoders


@dataclass
class RateConfig:
    name: str = "rate"
    cycles: int = 10  # counting window: the last run of each tick
    v_pair: list[int] = field(default_factory=lambda: [0, 1])  # v ~ r[v_pair[1]] - r[v_pair[0]]
    w_pair: list[int] = field(default_factory=lambda: [2, 3])
    sign_v: float = 1.0
    sign_w: float = 1.0
    levels: int = 0  # 0: no extra binning (cycles + 1 levels per output, 2*cycles + 1 per pair)

    def __post_init__(self) -> None:
        check(1 <= self.cycles <= 10**6, "decoder.cycles", "an integer in [1, 1000000]", self.cycles)
        for key in ("v_pair", "w_pair"):
            pair = list(getattr(self, key))
            check(len(pair) == 2 and all(isinstance(o, int) and o >= 0 for o in pair) and pair[0] != pair[1],
                  f"decoder.{key}", "two distinct output indices >= 0", pair)
        check(self.sign_v in (-1.0, 1.0), "decoder.sign_v", "+1 or -1", self.sign_v)
        check(self.sign_w in (-1.0, 1.0), "decoder.sign_w", "+1 or -1", self.sign_w)
        check(self.levels == 0 or 2 <= self.levels <= 10**6, "decoder.levels", "0 (off) or an integer in [2, 1000000]",
              self.levels)


@decoders.register("rate", RateConfig)
class RateDecoder(Decoder):
    kernel_module = "swarmlab.components.decoders"

    def __init__(self, cfg: RateConfig, **_):
        self.cfg = cfg
        self.n_outputs = 1 + max(*cfg.v_pair, *cfg.w_pair)  # the paper's pairs (0, 1), (2, 3): 4 outputs
        self.window = cfg.cycles

    def kernel_params(self) -> np.ndarray:
        c = self.cfg
        return np.array([c.cycles, *c.v_pair, *c.w_pair, c.sign_v, c.sign_w, c.levels], dtype=np.float64)

    def output_labels(self) -> list[str]:
        """Each output's contribution to v and w: with the pairs (0, 1), (2, 3), out0 '-v',
        out1 '+v', out2 '-w', out3 '+w' (signs follow sign_v / sign_w)."""
        labels = [f"out{o}" for o in range(self.n_outputs)]
        for pair, name, sign in ((self.cfg.v_pair, "v", self.cfg.sign_v), (self.cfg.w_pair, "w", self.cfg.sign_w)):
            for o, s in ((pair[1], sign), (pair[0], -sign)):
                labels[o] = f"out{o}: {'+' if s > 0 else '-'}{name}"
        return labels


@njit(cache=True, inline="always")  # into decode
def bin_level(d, levels):
    """d in [-1, 1] -> the nearest of `levels` equally spaced values in [-1, 1], ties toward zero."""
    if levels <= 0:
        return d
    step = 2.0 / (levels - 1)
    k = (d + 1.0) / step
    lo = np.floor(k + 1e-9)  # counts are exact multiples of 1/cycles: guard float noise
    frac = k - lo
    centre = (levels - 1) / 2.0
    if frac > 0.5 + 1e-9 or (abs(frac - 0.5) <= 1e-9 and abs(lo + 1 - centre) < abs(lo - centre)):
        lo += 1
    return lo * step - 1.0


@njit(cache=True, inline="always")  # into the controller's act: no call, no reference counts
def decode(p, counts, v_max, w_max):
    cycles = p[0]
    levels = int(p[7])
    dv = (counts[int(p[2])] - counts[int(p[1])]) / cycles
    dw = (counts[int(p[4])] - counts[int(p[3])]) / cycles
    return p[5] * v_max * bin_level(dv, levels), p[6] * w_max * bin_level(dw, levels)
