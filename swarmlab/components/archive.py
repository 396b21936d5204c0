"""The quality-diversity archive as a run's result: written with the run, read back by the tools.

A QD optimiser (`swarmlab.components.optimizers.qd`) gives its elites as `archive_table()`; the
`archive` reporter writes them into the run directory at every checkpoint and at the end:

  archive.npz   fitness [E], descriptors [E, D], cells [E] (the grid's flat index), the
                descriptor names, ranges [D, 2] and bins [D]: numbers only (read with
                allow_pickle=False)
  archive.csv   one row per elite: cell, fitness, every descriptor, the genome as JSON

Both are listed as the run's artifacts, so the MLflow reporter logs them. The drawings
(heatmap, gallery, clusters) are `swarmlab.tools.archive`'s. An optimiser without an archive
leaves the reporter idle, so it can stay in a run's list.
"""
from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swarmlab.core.contracts import Reporter
from swarmlab.core.errors import ConfigError
from swarmlab.core.files import atomic_write_bytes, atomic_write_text
from swarmlab.core.registry import reporters

NPZ, CSV = "archive.npz", "archive.csv"


def save(run_dir: Path, table: dict) -> list[Path]:
    """Write `table` (`archive_table()`) as archive.npz and archive.csv, each whole or not at all."""
    run_dir = Path(run_dir)
    buf = io.BytesIO()
    np.savez(buf, fitness=np.asarray(table["fitness"], dtype=float),
             descriptors=np.asarray(table["descriptors"], dtype=float), cells=np.asarray(table["cells"], np.int64),
             names=np.array(table["names"], dtype=str), ranges=np.asarray(table["ranges"], dtype=float),
             bins=np.asarray(table["bins"], dtype=np.int64))
    atomic_write_bytes(run_dir / NPZ, buf.getvalue())
    text = io.StringIO()
    w = csv.writer(text, lineterminator="\n")
    w.writerow(["cell", "fitness", *table["names"], "genome"])
    for i in range(len(table["fitness"])):
        w.writerow([int(table["cells"][i]), repr(float(table["fitness"][i])),
                    *[repr(float(d)) for d in table["descriptors"][i]],
                    json.dumps(table["genomes"][i], separators=(",", ":"))])
    atomic_write_text(run_dir / CSV, text.getvalue())
    return [run_dir / NPZ, run_dir / CSV]


@dataclass
class Archive:
    names: list[str]
    ranges: np.ndarray  # [D, 2]
    bins: np.ndarray  # [D]
    fitness: np.ndarray  # [E]
    descriptors: np.ndarray  # [E, D]
    cells: np.ndarray  # [E]
    genomes: list[dict]  # [E] genome JSON, as the controller writes it

    @property
    def coverage(self) -> float:
        return len(self.cells) / float(np.prod(self.bins))

    def qd_score(self, offset: float = 0.0) -> float:
        return float(np.sum(self.fitness - offset))


def load(run_dir: Path) -> Archive:
    """A run's archive (archive.npz + archive.csv); one-line ConfigError when missing or unreadable."""
    run_dir = Path(run_dir)
    npz, table = run_dir / NPZ, run_dir / CSV
    if not npz.is_file() or not table.is_file():
        raise ConfigError(f"{run_dir}: no archive ({NPZ} and {CSV}); only a quality-diversity run writes one")
    try:
        with np.load(npz, allow_pickle=False) as z:
            a = {k: z[k] for k in ("fitness", "descriptors", "cells", "names", "ranges", "bins")}
        rows = list(csv.reader(table.read_text().splitlines()))
        genomes = [json.loads(r[-1]) for r in rows[1:]]
    except Exception as exc:
        raise ConfigError(f"{npz}: not a readable archive ({type(exc).__name__})") from None
    if len(genomes) != len(a["fitness"]):
        raise ConfigError(f"{table}: {len(genomes)} genomes for {len(a['fitness'])} elites in {npz}")
    return Archive([str(n) for n in a["names"]], a["ranges"], a["bins"], a["fitness"],
                   a["descriptors"].reshape(len(a["fitness"]), -1), a["cells"], genomes)


@dataclass
class ArchiveConfig:
    name: str = "archive"


@reporters.register("archive", ArchiveConfig)
class ArchiveReporter(Reporter):
    """archive.npz / archive.csv of a quality-diversity run, at every checkpoint and at the end;
    the summary gets the archive's size, coverage and QD score."""

    order = 55

    def __init__(self, cfg, **_):
        super().__init__(cfg)
        self.written: list[Path] = []

    def _write(self, run) -> None:
        table = getattr(run.optimizer, "archive_table", None)
        if callable(table):
            self.written = save(run.run_dir, table())

    def on_flush(self, run) -> None:
        self._write(run)

    def on_finish(self, run, summary: dict) -> None:
        self._write(run)
        if self.written:
            summary["archive"] = {k: v for k, v in run.optimizer.epoch_stats().items()
                                  if k in ("archive_elites", "archive_coverage", "qd_score")}

    def artifacts(self, run) -> list[Path]:
        return [p for p in self.written if p.is_file()]
