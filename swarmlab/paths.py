"""Where swarmlab finds its config tree: `conf/` of a checkout, else the installed `swarmlab.conf`."""
from __future__ import annotations

import importlib.resources
from pathlib import Path


def conf_dir() -> Path:
    checkout = Path(__file__).resolve().parents[1] / "conf"
    if (checkout / "config.yaml").is_file():
        return checkout
    installed = Path(str(importlib.resources.files("swarmlab.conf")))
    if (installed / "config.yaml").is_file():
        return installed
    raise FileNotFoundError(f"swarmlab config tree not found (looked in {checkout} and {installed})")
