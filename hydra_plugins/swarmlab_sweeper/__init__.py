"""Hydra's basic sweeper without its second composition of every job.

`python -m swarmlab -m ...` composes and validates every job of a sweep before Hydra starts
(`swarmlab.__main__.SweepValidator`: one composition per distinct configuration). The basic
sweeper then composes every job again (`validate_batch_is_legal`), ~0.2 s a job: minutes
before a 10,000-job sweep submits anything. This sweeper is the basic one (the same jobs, the
same order, batches and directories) without that repeat. It lives in `hydra_plugins`, the
package Hydra takes sweepers from; `conf/hydra/sweeper/validated.yaml` selects it.
"""
from __future__ import annotations

from collections.abc import Sequence

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper


class ValidatedBasicSweeper(BasicSweeper):
    def validate_batch_is_legal(self, batch: Sequence[Sequence[str]]) -> None:
        """Every job was composed and validated before Hydra started (swarmlab.__main__.precompose)."""
