"""conf/ is found from a checkout and from an installed wheel."""
import os
import subprocess
import sys
import zipfile

from conftest import ROOT


def test_wheel_ships_the_config_tree(tmp_path):
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(ROOT), "-w", str(tmp_path)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    (wheel,) = tmp_path.glob("swarmlab-*.whl")
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    assert (site / "swarmlab" / "conf" / "config.yaml").is_file()
    env = dict(os.environ, PYTHONPATH=str(site))
    r = subprocess.run([sys.executable, "-c", "import swarmlab.core.paths as p; print(p.conf_dir())"], cwd=tmp_path,
                       capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == str(site / "swarmlab" / "conf")
    r = subprocess.run([sys.executable, "-m", "swarmlab", "experiment=paper_snn", "--cfg", "job"], cwd=tmp_path,
                       capture_output=True, text=True, env=env)
    assert r.returncode == 0 and "name: eons" in r.stdout, r.stderr
    # the authors' networks ship inside the wheel and run by their short name
    assert (site / "swarmlab" / "data" / "networks" / "authors_mill_7node.json").is_file()
    assert (site / "swarmlab" / "data" / "eons_paper_params.json").is_file()
    r = subprocess.run([sys.executable, "-c", "from swarmlab.core.paths import genome_path as g; print(g('authors_mill_52node'))"],
                       cwd=tmp_path, capture_output=True, text=True, env=env)
    assert r.returncode == 0 and r.stdout.strip() == str(site / "swarmlab" / "data" / "networks" / "authors_mill_52node.json")
