"""Test plugin (controller): one ignored gene; every robot stops."""
from dataclasses import dataclass

import numpy as np
from numba import njit

from swarmlab.core.contracts import Controller
from swarmlab.core.registry import controllers


@dataclass
class HoldConfig:
    name: str = "hold"


@controllers.register("hold", HoldConfig)
class Hold(Controller):
    kernel_module = __name__
    genome_kind = "vector"
    n_genes = 1

    def kernel_params(self, genomes):
        return (np.asarray(genomes, dtype=float).reshape(len(genomes), 1),)

    def example_genome(self):
        return np.zeros(1)

    def genome_to_json(self, genome):
        return {"genome": [float(g) for g in genome]}

    def genome_from_json(self, data, source="genome"):
        return np.asarray(data["genome"], dtype=float)


@njit(cache=True)
def init(p, c, n):
    return np.zeros(1)


@njit(cache=True)
def act(p, state, c, reading, v, w, n):
    for i in range(n):
        v[i] = 0.0
        w[i] = 0.0
