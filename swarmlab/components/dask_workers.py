"""The dask worker plugin of `evaluator=dask` (`swarmlab.components.evaluators`), in a module
of its own so that only a run that uses dask imports `distributed` (about a second)."""
from __future__ import annotations

from distributed.diagnostics.plugin import WorkerPlugin


class ShipPlugins(WorkerPlugin):
    """A dask worker plugin carrying the plugins' sources: every worker, present or joining
    later, writes them under its swarmlab cache and imports them, so a plugin component
    runs on workers started by hand, on another machine, or by a batch system, with no
    environment variable or shared path to set."""

    def __init__(self, files: dict[str, bytes]):
        import hashlib

        h = hashlib.sha256()
        for rel, data in sorted(files.items()):
            h.update(rel.encode() + b"\0" + data)
        self.digest = h.hexdigest()[:16]
        self.name = f"swarmlab-plugins-{self.digest}"
        self.files = files

    def setup(self, worker) -> None:
        from swarmlab.core.plugins import load_dir
        from swarmlab.core.registry import load_components

        load_components()  # the built-ins (and the worker's own ./plugins) first, as in the submitting process
        load_dir(self.write())

    def write(self):
        """The sources under the swarmlab cache, one folder per digest, each file written only
        when it is missing: the same path and modification time for every worker and run, so
        numba's on-disk cache of kernels that inline a plugin's code is found again."""
        import os
        import tempfile

        from swarmlab import cache_root

        root = cache_root() / "plugins" / self.digest
        for rel, data in self.files.items():
            path = root / rel
            if path.is_file() and path.read_bytes() == data:
                continue
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            os.replace(tmp, path)  # whole or not at all: workers of one machine write side by side
        return root
