"""The paper's symbolic binary controller (Gauci et al.).

Genome: four normalised numbers (v_a, w_a, v_b, w_b) in [0, 1]. Each is rounded to
the 0.05 grid (21 values, matching the SNN rate decoder's resolution) and mapped
linearly to [-v_max, v_max] / [-w_max, w_max]. (v_a, w_a) drive the agent while its
sensor sees something, (v_b, w_b) otherwise.

Compiled interface: `init(params, candidate, n)` -> per-agent state, and
`act(params, state, candidate, reading, v, w, n)` writing the controls.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from swarmlab.core.borrow import NOALIAS
from swarmlab.core.contracts import Controller
from swarmlab.core.errors import ConfigError, check, check_finite
from swarmlab.core.registry import controllers

GENES = ("v_a", "w_a", "v_b", "w_b")


MIN_ROUNDING = 1e-9


@dataclass
class SymbolicConfig:
    name: str = "symbolic"
    rounding: float = 0.05  # grid step in normalised units; 0 turns rounding off

    def __post_init__(self) -> None:
        check_finite("controller.rounding", self.rounding, "a grid step in [0, 1] (0 = off)", 0, 1)
        # g / rounding overflows to inf for a subnormal step; any step this small is no grid at all
        check(self.rounding == 0 or self.rounding >= MIN_ROUNDING, "controller.rounding",
              f"0 (off) or a grid step of at least {MIN_ROUNDING:g}", self.rounding)


@controllers.register("symbolic", SymbolicConfig)
class SymbolicController(Controller):
    kernel_module = "swarmlab.components.controllers.symbolic"
    genome_kind = "vector"
    n_genes = len(GENES)

    def __init__(self, cfg: SymbolicConfig, dynamics=None, **_):
        if dynamics is None:
            raise ConfigError("controller=symbolic: needs a dynamics (group `dynamics`): its v_max and w_max "
                              "scale the genes")
        self.cfg = cfg
        self.v_max = dynamics.v_max
        self.w_max = dynamics.w_max

    def quantise(self, genomes: np.ndarray) -> np.ndarray:
        g = np.clip(np.asarray(genomes, dtype=float), 0.0, 1.0)
        if self.cfg.rounding > 0:
            g = np.round(g / self.cfg.rounding) * self.cfg.rounding
        return g

    def actions(self, genomes) -> np.ndarray:
        """[C, 4] genomes -> [C, 4] physical actions (v_a, w_a, v_b, w_b)."""
        g = np.atleast_2d(np.asarray(genomes, dtype=float))
        if g.shape[-1] != self.n_genes:
            raise ConfigError(f"genome: expected {self.n_genes} numbers {GENES}, got shape {g.shape}")
        g = self.quantise(g)
        scale = np.array([self.v_max, self.w_max, self.v_max, self.w_max])
        return (2.0 * g - 1.0) * scale

    def kernel_params(self, genomes) -> tuple:
        return (np.ascontiguousarray(self.actions(genomes)),)

    def example_genome(self) -> np.ndarray:
        return np.full(self.n_genes, 0.5)

    def genome_to_json(self, genome) -> dict:
        g = [float(x) for x in np.asarray(genome, dtype=float)]
        a = self.actions([g])[0]
        return {"controller": "symbolic", "genome": g, "actions": dict(zip(GENES, map(float, a)))}

    def genome_from_json(self, data: dict, source: str = "genome") -> np.ndarray:
        g = data.get("genome") if isinstance(data, dict) else None
        if not isinstance(g, list) or len(g) != self.n_genes or not all(isinstance(x, (int, float)) for x in g):
            raise ConfigError(f"{source}: expected key 'genome' with {self.n_genes} numbers {GENES}")
        return np.asarray(g, dtype=float)

    def check_genome_data(self, data, source: str) -> None:
        """Genes are numbers in [0, 1] (no NaN, no booleans), before `genome_from_json` rounds them."""
        genes = data.get("genome") if isinstance(data, dict) else None
        if not isinstance(genes, list):
            raise ConfigError(f"{source}: expected key 'genome' with a list of numbers in [0, 1]")
        for i, g in enumerate(genes):
            if not (isinstance(g, (int, float)) and not isinstance(g, bool) and math.isfinite(g) and 0 <= g <= 1):
                raise ConfigError(f"{source}: genome[{i}]: expected a number in [0, 1], got {g!r}")


@njit(cache=True)
def init(p, c, n):
    return np.zeros(1)


@njit(cache=True, **NOALIAS)
def act(p, state, c, reading, v, w, n):
    a = p[0]
    for i in range(n):
        if reading[i] != 0:
            v[i] = a[c, 0]
            w[i] = a[c, 1]
        else:
            v[i] = a[c, 2]
            w[i] = a[c, 3]
