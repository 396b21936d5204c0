import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# everything the suite reads ships in the repository: the package's data (the authors' networks,
# the paper's settings) and the tests' own data (outputs of the real Caspian simulator)
DATA = ROOT / "swarmlab" / "data"
TEST_DATA = ROOT / "tests" / "data"
# the tiny settings of conf/experiment/smoke.yaml (one epoch of a 60-tick episode, no test
# scoring, figures, progress bar or tracking): a test names again only the values it needs
SMOKE = ["experiment=smoke"]


def smoke_settings() -> list[str]:
    """The smoke preset as plain overrides, for where the experiment slot is taken (a paper
    preset, a sweep over presets): its group choices, then its values, as `key=value`."""
    from omegaconf import OmegaConf

    preset = OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / "experiment" / "smoke.yaml"))
    out = []
    for entry in preset.pop("defaults", []):
        (key, value), = entry.items()
        value = f"[{','.join(map(str, value))}]" if isinstance(value, list) else value  # a list-valued group
        out.append(f"{key.removeprefix('override /')}={value}")
    preset.pop("tags", None)  # the preset's name, not a setting

    def walk(prefix, node):
        for k, v in node.items():
            if isinstance(v, dict):
                walk(f"{prefix}{k}.", v)
            else:
                out.append(f"{prefix}{k}={str(v).lower() if isinstance(v, bool) else v}")

    walk("", preset)
    return out


@pytest.fixture
def shared_data():
    """The data the package ships: networks/, caspian_paper_params.json, eons_paper_params.json."""
    assert (DATA / "networks").is_dir(), f"package data missing at {DATA}"
    return DATA


def run_cli(args, cwd, module="swarmlab", timeout=300, env=None):
    import subprocess

    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=e)
