"""The set of a run's reporters (neat-python's ReporterSet): every hook of the contract
(`swarmlab.core.contracts.Reporter`) called on each reporter in ascending `order`, ties in
config order.

A hook that raises stops the run, except `on_close`: every reporter is closed (a tracker
still records the status) and the first error is raised afterwards.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from swarmlab.core import registry


class ReporterSet:
    def __init__(self, configs: dict[str, Any]):
        names = list(configs)
        built = [registry.reporters.build(c) for c in configs.values()]
        order = sorted(range(len(built)), key=lambda k: (int(getattr(built[k], "order", 50)), k))
        self.names = [names[k] for k in order]
        self.reporters = [built[k] for k in order]

    def __iter__(self):
        return iter(self.reporters)

    def __len__(self) -> int:
        return len(self.reporters)

    def start(self, run) -> None:
        for r in self.reporters:
            r.on_start(run)

    def epoch(self, run, record: dict) -> None:
        for r in self.reporters:
            r.on_epoch(run, record)

    def flush(self, run) -> None:
        for r in self.reporters:
            r.on_flush(run)

    def finish(self, run, summary: dict) -> None:
        for r in self.reporters:
            r.on_finish(run, summary)

    def close(self, run, status: str) -> None:
        first: BaseException | None = None
        for r in self.reporters:
            try:
                r.on_close(run, status)
            except BaseException as exc:  # noqa: BLE001 -- the others still close; raised below
                if first is None:
                    first = exc
                    status = "FAILED" if status == "FINISHED" else status
        if first is not None:
            raise first

    def metrics(self, run, metrics: dict, step: int) -> None:
        for r in self.reporters:
            r.on_metrics(run, metrics, step)

    def artifacts(self, run) -> list[Path]:
        return [Path(p) for r in self.reporters for p in (r.artifacts(run) or [])]

    def state(self) -> dict:
        return {name: r.state() for name, r in zip(self.names, self.reporters)}

    def restore(self, states: dict | None) -> None:
        for name, r in zip(self.names, self.reporters):
            if states and name in states:
                r.restore(states[name])
