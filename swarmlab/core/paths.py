"""Where swarmlab finds its config tree: `conf/` of a checkout, else `swarmlab/conf` of an installed wheel."""
from __future__ import annotations

from pathlib import Path


def conf_dir() -> Path:
    here = Path(__file__).resolve().parent.parent  # the swarmlab package
    for candidate in (here.parent / "conf", here / "conf"):  # checkout / editable install, then wheel
        if (candidate / "config.yaml").is_file():
            return candidate
    raise FileNotFoundError(f"swarmlab config tree not found (looked in {here.parent / 'conf'} and {here / 'conf'})")


def data_dir() -> Path:
    """Data shipped with the package: the authors' networks (`networks/`) and the paper's settings."""
    return Path(__file__).resolve().parent.parent / "data"


def shipped_networks() -> dict[str, Path]:
    """Networks that ship with swarmlab, by short name (`authors_mill_7node`, `authors_mill_52node`)."""
    return {p.stem: p for p in sorted((data_dir() / "networks").glob("*.json"))}


def genome_path(value: str) -> Path:
    """A genome argument: a file path, or the short name of a shipped network."""
    path = Path(value)
    if not path.exists() and "/" not in value and path.suffix in ("", ".json"):
        shipped = shipped_networks().get(path.stem)
        if shipped is not None:
            return shipped
    return path
