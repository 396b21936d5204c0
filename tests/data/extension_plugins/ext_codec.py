"""Test plugins (encoder, decoder): a silent encoder (no input spikes) and a decoder that halts."""
from dataclasses import dataclass

from numba import njit

from swarmlab.core.contracts import Decoder, Encoder
from swarmlab.core.registry import decoders, encoders


@dataclass
class SilentConfig:
    name: str = "silent"


@encoders.register("silent", SilentConfig)
class Silent(Encoder):
    kernel_module = __name__
    n_inputs = 2
    max_spikes = 1


@njit(cache=True)
def encode(p, h, inputs, offsets, charges):
    return 0


@dataclass
class HaltConfig:
    name: str = "halt"


@decoders.register("halt", HaltConfig)
class Halt(Decoder):
    kernel_module = __name__
    n_outputs = 4
    window = 10


@njit(cache=True)
def decode(p, counts, v_max, w_max):
    return 0.0, 0.0
