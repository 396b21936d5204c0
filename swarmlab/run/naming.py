"""Names that say what a run is: experiment or preset, components, seed, and a short hash
of the overrides that change the result.

    paper_snn/snn-eons/s0/3f9a1c      experiment=paper_snn seed=0 epochs=100
    ablation_rate3/snn-eons/s0        experiment=ablation_rate3 seed=0
    symbolic-cmaes/s2/7b20e4          seed=2 world.n_agents=20

Left out of the hash: the seed and the preset (both named already) and the settings that
do not change what a run computes (where it runs, what it prints, where it logs).
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

# overrides whose key starts with one of these leave the result unchanged
NEUTRAL = ("seed", "experiment", "hydra", "progress", "figures", "verbose", "animate", "resume", "objective",
           "checkpoint_every", "reporter", "evaluator", "tags")


def result_overrides(overrides) -> list[str]:
    """The command-line overrides that change what a run computes, sorted."""
    out = []
    for o in overrides or ():
        key = str(o).lstrip("+~").split("=", 1)[0]
        if key.split(".", 1)[0].split("/", 1)[0] in NEUTRAL:
            continue
        out.append(str(o).lstrip("+"))
    return sorted(out)


def overrides_hash(overrides, plugins: dict | None = None) -> str:
    """Six hex digits of the result-changing overrides and the source digests of the plugin
    modules the run uses ('' when there are neither: built-in runs keep their names)."""
    kept = result_overrides(overrides) + [f"plugin:{m}={d}" for m, d in sorted((plugins or {}).items())]
    if not kept:
        return ""
    return hashlib.sha1("\n".join(kept).encode()).hexdigest()[:6]


def plugin_digests(cfg) -> dict[str, str]:
    """module -> 12 hex digits of its source, for every plugin module that registered a component
    this config uses: a plugin whose code changed gives another run name and hash."""
    import sys

    from swarmlab.core import registry

    out = {}
    for group, reg in registry.REGISTRIES.items():
        node = cfg.get(group) if hasattr(cfg, "get") else None
        if node is None:
            continue
        names = [str(v.get("name")) for v in node.values()] if group == "reporter" else [str(node.get("name"))]
        for name in names:
            try:
                origin = reg.entry(name).origin
            except Exception:  # unknown names are refused elsewhere, in one line
                continue
            if origin == "swarmlab" or origin.startswith("swarmlab."):
                continue
            path = getattr(sys.modules.get(origin), "__file__", None)
            if path and Path(path).is_file():
                out[origin] = hashlib.sha256(Path(path).read_bytes()).hexdigest()[:12]
    return out


def run_overrides(run_dir) -> list[str]:
    """A run directory's command-line overrides (.hydra/overrides.yaml), [] when unknown."""
    path = Path(run_dir) / ".hydra" / "overrides.yaml"
    if not path.is_file():
        return []
    from omegaconf import OmegaConf

    try:
        data = OmegaConf.to_container(OmegaConf.load(path))
    except Exception:
        return []
    return [str(x) for x in data] if isinstance(data, list) else []


def run_name(cfg, overrides=()) -> str:
    """`experiment/controller-optimizer/s<seed>[/hash]` for a composed config and its overrides."""
    experiment = (cfg.get("tags") or {}).get("experiment")
    parts = [str(experiment)] if experiment else []
    parts.append(f"{cfg.controller.name}-{cfg.optimizer.name}")
    parts.append(f"s{cfg.seed}")
    h = overrides_hash(overrides, plugin_digests(cfg))
    if h:
        parts.append(h)
    return "/".join(parts)


def pipeline_name(cfg, overrides=()) -> str:
    """What a seed sweep varies over: the run's name without the seed, e.g. `paper_snn/snn-eons/3f9a1c`."""
    parts = run_name(cfg, overrides).split("/")
    return "/".join(p for p in parts if p != f"s{cfg.seed}")


def flatten(d: Any, prefix: str = "") -> dict[str, str]:
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(flatten(v, f"{prefix}{k}."))
    else:
        out[prefix[:-1]] = json.dumps(d) if isinstance(d, (list, tuple)) else str(d)
    return out
