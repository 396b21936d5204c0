"""Where swarmlab finds its config tree: `conf/` of a checkout, else `swarmlab/conf` of an installed wheel."""
from __future__ import annotations

from pathlib import Path


def conf_dir() -> Path:
    here = Path(__file__).resolve().parent
    for candidate in (here.parent / "conf", here / "conf"):  # checkout / editable install, then wheel
        if (candidate / "config.yaml").is_file():
            return candidate
    raise FileNotFoundError(f"swarmlab config tree not found (looked in {here.parent / 'conf'} and {here / 'conf'})")
