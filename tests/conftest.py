import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# everything the suite reads ships in the repository: the package's data (the authors' networks,
# the paper's settings) and the tests' own data (outputs of the real Caspian simulator)
DATA = ROOT / "swarmlab" / "data"
TEST_DATA = ROOT / "tests" / "data"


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
