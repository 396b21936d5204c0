"""CMA-ES through pycma's ask / tell.

It speaks the optimiser contract (`swarmlab.core.contracts.Optimizer`), so the experiment
loop does not know which optimiser it drives. pycma minimises, so it is told -fitness.
"""
from __future__ import annotations

import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swarmlab.core.contracts import Optimizer
from swarmlab.core.errors import check, check_finite
from swarmlab.core.registry import optimizers


# pycma's stop conditions in plain words (cma.CMAOptions() has them all)
STOP_MEANINGS = {
    "tolfunhist": "the best fitness of the recent epochs stopped changing",
    "tolfun": "the recent best and the whole population stopped changing",
    "tolflatfitness": "every candidate of the population scored the same",
    "tolstagnation": "the median fitness stopped improving",
    "tolx": "every step size fell below its tolerance",
    "tolconditioncov": "the search distribution became ill-conditioned",
    "maxiter": "pycma's own iteration limit",
    "maxfevals": "pycma's own evaluation limit",
}

@dataclass
class CMAESConfig:
    name: str = "cmaes"
    x0: float = 0.5  # initial mean, every gene
    sigma0: float = 0.2
    lower: float = 0.0
    upper: float = 1.0
    popsize: int = 100  # P
    log_files: bool = True  # pycma's outcmaes/ logs, kept in the run's output directory

    def __post_init__(self) -> None:
        # the genome's genes live in [0, 1] (the controller maps them to actions): a bound outside
        # lets pycma propose genes no controller reads as meant
        check_finite("optimizer.lower", self.lower, "a bound in [0, 1] (the genes' range)", 0, 1)
        check_finite("optimizer.upper", self.upper, "a bound in [0, 1] (the genes' range)", 0, 1)
        check(self.lower < self.upper, "optimizer.lower", f"less than optimizer.upper = {self.upper}", self.lower)
        check_finite("optimizer.x0", self.x0, f"an initial mean in [optimizer.lower, optimizer.upper] = "
                     f"[{self.lower}, {self.upper}]", self.lower, self.upper)
        check_finite("optimizer.sigma0", self.sigma0, f"a positive finite step size, at most optimizer.upper - "
                     f"optimizer.lower = {self.upper - self.lower}", 0, self.upper - self.lower, low_open=True)
        check(self.popsize >= 2, "optimizer.popsize", "an integer >= 2", self.popsize)


def pycma_seed(seed: int) -> int:
    """pycma treats seed 0 (and None) as 'seed from the clock'; derive a non-zero seed instead."""
    return int(np.random.SeedSequence(seed).generate_state(1)[0] % (2**31 - 2)) + 1


def import_cma():
    """pycma, without two imports it makes at import time for parts swarmlab never uses:
    scipy.stats (a surrogate model's rank correlation, for which pycma has its own
    fallback) and matplotlib.pyplot (the interactive shortcuts of `cma.s`). They are most
    of the seconds `import cma` takes; later imports of either in this process are not
    affected."""
    if "cma" in sys.modules:
        return sys.modules["cma"]
    blocked = [m for m in ("scipy.stats", "matplotlib") if m not in sys.modules]
    for m in blocked:
        sys.modules[m] = None  # an ImportError, which pycma catches
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # cma.s: "Could not import matplotlib.pyplot"
            import cma
    finally:
        for m in blocked:
            if m in sys.modules and sys.modules[m] is None:
                del sys.modules[m]
    return cma


@optimizers.register("cmaes", CMAESConfig)
class CMAES(Optimizer):
    genome_kind = "vector"

    def __init__(self, cfg: CMAESConfig, controller, seed: int, output_dir: Path | None = None, **_):
        cma = import_cma()  # only when used

        self.cfg = cfg
        self.n_genes = controller.n_genes
        prefix = str(Path(output_dir) / "outcmaes") + "/" if (output_dir and cfg.log_files) else None
        opts = {
            "bounds": [cfg.lower, cfg.upper],
            "popsize": cfg.popsize,
            "seed": pycma_seed(seed),
            "verbose": -3 if prefix else -9,  # -3: no printing, but the log files are written
            "maxiter": np.inf,  # the experiment loop owns the epoch budget
        }
        if prefix:
            Path(prefix).mkdir(parents=True, exist_ok=True)
            opts["verb_filenameprefix"] = prefix
        else:
            opts["verb_log"] = 0
        self.es = cma.CMAEvolutionStrategy([cfg.x0] * self.n_genes, cfg.sigma0, opts)
        self._best: tuple[np.ndarray, float] | None = None

    def ask(self) -> list[np.ndarray]:
        return [np.asarray(x) for x in self.es.ask()]

    def tell(self, genomes, fitness) -> None:
        fitness = np.asarray(fitness, dtype=float)
        self.es.tell(genomes, list(-fitness))
        if self.cfg.log_files:
            self.es.logger.add()
        i = int(np.argmax(fitness))
        if self._best is None or fitness[i] > self._best[1]:
            self._best = (np.array(genomes[i]), float(fitness[i]))

    def stop(self) -> str | None:
        reasons = self.es.stop()
        return ",".join(sorted(reasons)) if reasons else None

    @classmethod
    def explain_stop(cls, reason: str) -> str:
        return "; ".join(f"{r}: {STOP_MEANINGS[r]}" for r in reason.split(",") if r in STOP_MEANINGS)

    @property
    def best(self) -> tuple[np.ndarray, float]:
        return self._best

    # pycma samples through numpy's global generator, so an exact resume restores it too
    def state(self) -> dict:
        return {"format": "swarmlab-cmaes-2", "es": es_state(self.es), "best": self._best,
                "np_global": np.random.get_state()}

    def restore(self, state: dict) -> None:
        if state.get("format") != "swarmlab-cmaes-2":
            raise ValueError(f"cmaes.restore: not a CMA-ES state (format {state.get('format')!r})")
        self.es = restore_es(self.es, state["es"])
        best = state["best"]
        self._best = None if best is None else (np.asarray(best[0], dtype=float), float(best[1]))
        np.random.set_state(state["np_global"])


# -- pycma's state as data --------------------------------------------------------------
# pycma has no data-only state format, and pickling its CMAEvolutionStrategy would make a
# checkpoint that runs code when read. Its state is a graph of pycma objects over plain
# values and arrays, so it is written as that graph: each pycma object as its class name
# and attributes (dict and list subclasses with their items), shared objects and arrays once
# (later uses refer back, as a pickle would). It is read back onto the strategy this run
# built from the same config: objects are reused where the new strategy has one of the same
# class, else made with the class's __new__ alone (pycma's classes only; no __init__, no
# __setstate__ runs). The options (the config, already compared by the resume) and the log
# writer's file names are the new strategy's own; so are functions and methods, which are
# never written.
_KEPT_CLASSES = {"cma.options_parameters.CMAOptions": "opts"}
# the log writer's counters are state, its file names are this run's (a file must not choose where to write)
_KEPT_ATTRS = {"cma.logger.CMADataLogger": {"name_prefix", "file_names", "file_stoppings", "file_parameters",
                                            "key_names", "_key_names_with_annotation"},
               "cma.evolution_strategy.CMAEvolutionStrategy": {"inputargs", "inopts"}}


def _class_name(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def _is_pycma(obj) -> bool:
    module = type(obj).__module__ or ""
    return module == "cma" or module.startswith("cma.")


def es_state(es) -> dict:
    """The strategy `es` as a tree of plain values and numpy arrays (`swarmlab.run.checkpoints`' types)."""
    ids: dict[int, int] = {}
    keep = (type(None), bool, int, float, str, bytes, np.generic)

    def enc(v):
        if isinstance(v, keep):
            return v
        if id(v) in ids:
            return {"ref": ids[id(v)]}
        if isinstance(v, np.ndarray):
            if v.dtype.hasobject:
                return {"keep": True}
            ids[id(v)] = n = len(ids)
            return {"id": n, "array": v}
        if type(v) is tuple:
            return {"tuple": [enc(x) for x in v]}
        if type(v) is range:
            return {"range": [v.start, v.stop, v.step]}
        if type(v) in (set, frozenset):
            return {"set": [enc(x) for x in v], "frozen": type(v) is frozenset}
        if type(v) in (list, dict) or _is_pycma(v):
            if _is_pycma(v) and _class_name(type(v)) in _KEPT_CLASSES:
                return {"keep": _KEPT_CLASSES[_class_name(type(v))]}
            ids[id(v)] = n = len(ids)
            node: dict = {"id": n}
            if _is_pycma(v):
                node["class"] = _class_name(type(v))
                kept = _KEPT_ATTRS.get(node["class"], ())
                node["attrs"] = {k: {"keep": True} if k in kept else enc(x)
                                 for k, x in (vars(v).items() if hasattr(v, "__dict__") else ())}
            if isinstance(v, dict):
                node["dict"] = [[enc(k), enc(x)] for k, x in v.items()]
            elif isinstance(v, list):
                node["list"] = [enc(x) for x in v]
            return node
        return {"keep": True}  # a function, method, class or foreign object: the new strategy's own

    return enc(es)


_MISSING = object()


def _pycma_class(name: str) -> type:
    """A pycma class by its name, from modules already imported (nothing is imported for a file)."""
    for module in sorted((m for m in sys.modules if m == "cma" or m.startswith("cma.")), key=len, reverse=True):
        if name.startswith(module + "."):
            obj = sys.modules[module]
            for part in name[len(module) + 1:].split("."):
                obj = getattr(obj, part, None)
            if isinstance(obj, type) and _class_name(obj) == name:
                return obj
    raise ValueError(f"cmaes state: {name!r} is not a pycma class")


def restore_es(fresh, tree: dict):
    """The strategy of `es_state`'s tree, read onto `fresh` (built by this run from the same config)."""
    made: dict[int, object] = {}
    claimed: set[int] = set()

    def dec(old, v):
        if not isinstance(v, dict):
            return v
        if "keep" in v:
            if old is _MISSING and v["keep"] in _KEPT_CLASSES.values():
                return vars(fresh)[v["keep"]]  # e.g. the stop conditions' reference to the options, made lazily
            if old is _MISSING:
                raise ValueError("cmaes state: a kept value the new strategy does not have")
            return old
        if "ref" in v:
            return made[v["ref"]]
        if "range" in v:
            start, stop, step = (int(x) for x in v["range"])
            return range(start, stop, step)
        if "set" in v:
            items = [dec(_MISSING, x) for x in v["set"]]
            return frozenset(items) if v.get("frozen") else set(items)
        if "tuple" in v:
            items = v["tuple"]
            olds = list(old) if type(old) is tuple and len(old) == len(items) else [_MISSING] * len(items)
            return tuple(dec(o, x) for o, x in zip(olds, items))
        n = v["id"]
        if "array" in v:
            made[n] = a = np.array(v["array"], copy=True)
            return a
        if id(old) in claimed:
            old = _MISSING  # the new strategy shares an object the saved one did not: make another
        if "class" in v:
            cls = type(old) if old is not _MISSING and _class_name(type(old)) == v["class"] else _pycma_class(v["class"])
            obj = old if type(old) is cls else cls.__new__(cls)
        elif "dict" in v:
            obj = old if type(old) is dict else {}
        else:
            obj = old if type(old) is list else []
        made[n] = obj
        claimed.add(id(obj))
        if "class" in v:
            if v["class"] in _KEPT_CLASSES:
                raise ValueError(f"cmaes state: {v['class']} is this run's own, not read from a file")
            attrs = vars(obj)
            kept = _KEPT_ATTRS.get(v["class"], ())  # whatever the file says
            new = {k: dec(attrs.get(k, _MISSING), {"keep": True} if k in kept else x) for k, x in v["attrs"].items()}
            attrs.clear()
            attrs.update(new)
        if "dict" in v:
            pairs = [(dec(_MISSING, k), x) for k, x in v["dict"]]
            new = [(k, dec(dict.get(obj, k, _MISSING), x)) for k, x in pairs]
            dict.clear(obj)
            dict.update(obj, new)
        if "list" in v:
            olds = list.copy(obj) if len(obj) == len(v["list"]) else [_MISSING] * len(v["list"])
            new = [dec(o, x) for o, x in zip(olds, v["list"])]
            list.clear(obj)
            list.extend(obj, new)
        return obj

    es = dec(fresh, tree)
    if type(es) is not type(fresh):
        raise ValueError("cmaes state: not a CMAEvolutionStrategy")
    return es
