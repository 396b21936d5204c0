"""Hydra callback run once before a sweep's jobs start: compile the episode kernel.

Several processes compiling the same numba kernel into an empty on-disk cache at once
have crashed numba (issues #10128, #4807); compiling it once in the parent first means
every job only loads the cached machine code.
"""
from __future__ import annotations

from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig


class WarmKernels(Callback):
    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        from swarmlab.core import assembly

        try:
            episode = assembly.build_episode(assembly.component_configs(config))
            episode.run([episode.controller.example_genome()], spawn_seeds=[0])
        except Exception:
            return  # only a warm-up: the jobs report their own errors
