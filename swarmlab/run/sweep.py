"""The episode kernel compiled once per machine (CPU model) before a sweep's jobs load it.

Several processes compiling the same numba kernel into an empty on-disk cache at once
have crashed numba (issues #10128, #4807). numba's cache takes no lock: every file is written
to a uuid-named temporary and `os.replace`d, so a reader never sees half a file, but the
index (`*.nbi`) is read, extended and written back whole, so writers side by side can drop
each other's entries or leave an index that names another writer's data file. So one process
compiles while the others wait, then they all load the same cached machine code:

- jobs on this machine (the basic, joblib and submitit-local launchers): `WarmKernels`
  compiles in the sweep's own process before the jobs start;
- jobs on other machines (`hydra/launcher=slurm`): nothing is compiled on the login node,
  whose CPU may not be the nodes'; the first job of each CPU model compiles on its node
  (`warm_on_node`, called by hydra_plugins/swarmlab_launcher before the job runs) under a
  file lock in that model's cache folder (`NUMBA_CACHE_DIR`, keyed by `swarmlab.cpu_key`), and
  the jobs that start beside it wait for the lock and then load what it wrote.
A marker file per kernel in the cache folder says it was compiled there, so later jobs skip
the lock.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

# the groups that make up the compiled episode (the optimiser, evaluator and reporters do not)
KERNEL_GROUPS = ("world", "dynamics", "sensor", "controller", "encoder", "decoder", "fitness", "descriptor")
LOCK_SECONDS = 3600.0  # a compile takes seconds to minutes; a lock held longer is a hung job


def runs_elsewhere(config: DictConfig) -> bool:
    """Whether the sweep's launcher runs its jobs on other machines (SLURM)."""
    target = str(OmegaConf.select(config, "hydra.launcher._target_", default="") or "")
    return "SlurmLauncher" in target


def kernel_marker(config: DictConfig) -> Path:
    """This kernel's marker in this machine's numba cache folder."""
    key = {g: OmegaConf.to_container(config[g], resolve=True) for g in KERNEL_GROUPS if config.get(g) is not None}
    digest = hashlib.sha256(repr(sorted(key.items())).encode()).hexdigest()[:16]
    return Path(os.environ["NUMBA_CACHE_DIR"]) / "warm" / digest


def compile_kernel(config: DictConfig) -> None:
    from swarmlab.core import assembly

    episode = assembly.build_episode(assembly.component_configs(config))
    episode.run([episode.controller.example_genome()], spawn_seeds=[0])


def warm(config: DictConfig) -> None:
    """Compile this config's kernel into this machine's cache unless it is there; one process
    at a time (the lock), the others wait and find the marker."""
    from filelock import FileLock

    marker = kernel_marker(config)
    if marker.exists():
        return
    marker.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(str(marker) + ".lock", timeout=LOCK_SECONDS):
        if marker.exists():  # compiled by the job that held the lock before us
            return
        compile_kernel(config)
        marker.touch()


def warm_on_node(config: DictConfig) -> None:
    """Before a job on a cluster node: compile there if no job of this CPU model has yet."""
    try:
        warm(config)
    except Exception:
        return  # only a warm-up: the job reports its own errors


class WarmKernels(Callback):
    """Hydra callback run once before a sweep's jobs start: compile the kernel on this machine,
    for the launchers whose jobs run here."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        if runs_elsewhere(config):
            return  # the login node's CPU is not the nodes': each node's first job compiles
        try:
            warm(config)
        except Exception:
            return  # only a warm-up: the jobs report their own errors
