"""Interpolation across groups: the composed config is typed once, on the whole of it, so a
group's value may name another group's (`fitness.window=${world.ticks}`) on the command
line, in a preset and as a plugin dataclass's default (`dt: float = "${dynamics.dt}"`), and
a component gets the other groups it needs through the builder's context."""
import json
import os
import subprocess
import sys
import textwrap

import pytest
from omegaconf import OmegaConf

from conftest import run_cli
from swarmlab.core import assembly, registry
from swarmlab.core.errors import ConfigError

TINY = ["epochs=1", "spawns.test=[]", "~reporter.mlflow", "figures=false", "progress=false", "optimizer.popsize=4",
        "evaluator.threads=1"]

# a fitness whose score is its own `dt * scale`: `dt` defaults to the dynamics' tick length by
# interpolation, and the constructor takes only `dynamics` from the builder's context
DT_SCORE = '''
from dataclasses import dataclass

import numpy as np
from numba import njit

from swarmlab.core.contracts import Fitness
from swarmlab.core.registry import fitnesses


@dataclass
class DtScoreConfig:
    name: str = "dt_score"
    dt: float = "${dynamics.dt}"  # the tick length, the dynamics' own
    scale: float = 1.0
    window: int = 10


@fitnesses.register("dt_score", DtScoreConfig)
class DtScore(Fitness):
    kernel_module = __name__
    n_features = 1

    def __init__(self, cfg, dynamics):
        self.cfg = cfg
        self.context_dt = dynamics.cfg.dt

    def reduce(self, series):
        return np.full(series.shape[:-2], self.cfg.dt * self.cfg.scale)


@njit(cache=True)
def tick(p, x, y, hx, hy, n, out):
    out[0] = 0.0
'''

DT_PRESET = '''\
# @package _global_
defaults:
  - override /fitness: dt_score
dynamics:
  dt: 0.5
fitness:
  scale: ${dynamics.dt}
  window: ${world.ticks}
world:
  ticks: 40
'''

# a YAML option with no schema in its defaults: typed by laying it over its dataclass
WHOLE_EPISODE = '''\
name: circliness
window: ${world.ticks}
'''


@pytest.fixture
def plugin_dir(tmp_path):
    d = tmp_path / "interp_plugins"
    (d / "conf" / "experiment").mkdir(parents=True)
    (d / "conf" / "fitness").mkdir(parents=True)
    (d / "dt_score.py").write_text(DT_SCORE)
    (d / "conf" / "experiment" / "dt_preset.yaml").write_text(DT_PRESET)
    (d / "conf" / "fitness" / "whole_episode.yaml").write_text(WHOLE_EPISODE)
    return d


# ---------------------------------------------------------------------------------------------- command line
def test_window_follows_world_ticks_when_composed():
    cfg = assembly.compose(["fitness.window=${world.ticks}", "world.ticks=123"])
    run = assembly.typed_config(cfg)
    assert run.fitness.window == 123 and run.world.ticks == 123
    assert registry.fitnesses.config_object(cfg.fitness).window == 123  # a group alone, in its config
    episode = assembly.build_episode(assembly.component_configs(cfg))
    assert episode.fitness.cfg.window == 123 and episode.spec["fitness"]["window"] == 123
    assert OmegaConf.to_container(cfg.fitness)["window"] == "${world.ticks}"  # the composed config is left as it was


def test_window_follows_world_ticks_on_the_command_line(tmp_path):
    run_dir = tmp_path / "run"
    r = run_cli(["fitness.window=${world.ticks}", "world.ticks=40", *TINY, f"hydra.run.dir={run_dir}"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    assert json.loads((run_dir / "summary.json").read_text())["epochs"] == 1
    loaded = assembly.load_run(run_dir)
    assert loaded.configs["fitness"].window == 40 == loaded.configs["world"].ticks


def test_a_bad_interpolation_fails_in_one_line(tmp_path):
    with pytest.raises(ConfigError, match=r"^fitness\.window: Interpolation key 'world\.nope' not found$"):
        assembly.typed_config(assembly.compose(["fitness.window=${world.nope}"]))
    run_dir = tmp_path / "run"
    r = run_cli(["fitness.window=${world.nope}", *TINY, f"hydra.run.dir={run_dir}"], cwd=tmp_path)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1, r.stderr[-3000:]
    assert lines[0].startswith("swarmlab: error: fitness.window: ") and "world.nope" in lines[0], lines[0]
    assert not run_dir.exists() and not (tmp_path / "outputs").exists()


# ---------------------------------------------------------------------------------------------- plugins, presets
COMPOSED = textwrap.dedent('''
    import json
    from swarmlab.core import assembly
    out = {}
    cfg = assembly.compose(["fitness=dt_score", "dynamics.dt=0.25"])
    components = assembly.build_components(assembly.component_configs(cfg))
    out["default"] = [assembly.typed_config(cfg).fitness.dt, components["fitness"].context_dt]
    run = assembly.typed_config(assembly.compose(["experiment=dt_preset"]))
    out["preset"] = [run.dynamics.dt, run.fitness.dt, run.fitness.scale, run.fitness.window]
    run = assembly.typed_config(assembly.compose(["experiment=dt_preset", "dynamics.dt=0.125"]))
    out["preset_override"] = [run.fitness.dt, run.fitness.scale]
    out["yaml"] = assembly.typed_config(assembly.compose(["fitness=whole_episode", "world.ticks=77"])).fitness.window
    print(json.dumps(out))
''')


def test_plugin_default_and_preset_interpolate_composed(tmp_path, plugin_dir):
    env = {**os.environ, "SWARMLAB_PLUGINS": str(plugin_dir)}
    r = subprocess.run([sys.executable, "-c", COMPOSED], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["default"] == [0.25, 0.25]  # the dataclass default, resolved; the context's dynamics agrees
    assert out["preset"] == [0.5, 0.5, 0.5, 40]
    assert out["preset_override"] == [0.125, 0.125]  # the command line wins, and both follow it
    assert out["yaml"] == 77


def test_plugin_preset_runs_with_interpolated_values(tmp_path, plugin_dir):
    """The whole run: the score is dt * scale = 0.5 * 0.5, both taken from dynamics.dt."""
    run_dir = tmp_path / "run"
    r = run_cli(["experiment=dt_preset", *TINY, f"hydra.run.dir={run_dir}"], cwd=tmp_path,
                env={"SWARMLAB_PLUGINS": str(plugin_dir)})
    assert r.returncode == 0, r.stderr[-3000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["components"]["fitness"] == "dt_score"
    assert summary["best"]["train"] == pytest.approx(0.25, abs=0)
