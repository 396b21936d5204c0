"""Reporters: a plugin reporter sees every epoch of every run of a sweep; the list-valued group
picks, adds and drops reporters; hooks run in order; a failing close still closes the rest."""
import json
import textwrap

import pytest

from conftest import run_cli

TALLY = '''
    import json
    from dataclasses import dataclass

    from swarmlab.core.contracts import Reporter
    from swarmlab.core.registry import reporters


    @dataclass
    class TallyConfig:
        name: str = "tally"
        path: str = "tally.jsonl"


    @reporters.register("tally", TallyConfig)
    class Tally(Reporter):
        def _write(self, **line):
            with open(self.cfg.path, "a") as f:
                f.write(json.dumps(line) + "\\n")

        def on_start(self, run):
            self._write(seed=int(run.cfg.seed), event="start")

        def on_epoch(self, run, record):
            self._write(seed=int(run.cfg.seed), event="epoch", epoch=run.epoch, best=record["train/best"])

        def on_metrics(self, run, metrics, step):
            self._write(seed=int(run.cfg.seed), event="metrics", keys=sorted(metrics))

        def on_finish(self, run, summary):
            self._write(seed=int(run.cfg.seed), event="finish", epochs=summary["epochs"])

        def on_close(self, run, status):
            self._write(seed=int(run.cfg.seed), event="close", status=status)
'''
TINY = ["epochs=3", "world.ticks=60", "fitness.window=30", "optimizer.popsize=4", "progress=false", "figures=false"]


def plugin(tmp_path):
    d = tmp_path / "myplugins"
    d.mkdir()
    (d / "tally.py").write_text(textwrap.dedent(TALLY))
    return {"SWARMLAB_PLUGINS": str(d)}


@pytest.mark.slow
def test_a_plugin_reporter_receives_every_epoch_of_a_sweeps_runs(tmp_path):
    out = tmp_path / "tally.jsonl"
    r = run_cli(["-m", "seed=1,2", *TINY, "spawns.test=1..2", "~reporter.mlflow", "+reporter=tally",
                 f"reporter.tally.path={out}", f"hydra.sweep.dir={tmp_path / 'sweep'}"],
                cwd=tmp_path, env=plugin(tmp_path), timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    for seed in (1, 2):
        mine = [x for x in lines if x["seed"] == seed]
        assert [x["event"] for x in mine] == ["start", "epoch", "epoch", "epoch", "metrics", "finish", "close"]
        assert [x["epoch"] for x in mine if x["event"] == "epoch"] == [1, 2, 3]
        assert mine[4]["keys"] == ["test/max", "test/mean", "test/median", "test/min", "test/std"]
        assert mine[-1]["status"] == "FINISHED"
        run = next(p.parent for p in (tmp_path / "sweep").rglob("summary.json")
                   if json.loads(p.read_text())["seed"] == seed)
        history = [json.loads(x) for x in (run / "history.jsonl").read_text().splitlines()]
        assert [x["best"] for x in mine if x["event"] == "epoch"] == [h["train/best"] for h in history]


@pytest.mark.slow
def test_reporter_list_picks_exactly_these(tmp_path):
    run = tmp_path / "run"
    r = run_cli([*TINY, "spawns.test=1..2", "figures=true", "reporter=[history,checkpoint]", f"hydra.run.dir={run}"],
                cwd=tmp_path, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    names = {p.name for p in run.iterdir()}
    assert {"history.jsonl", "checkpoint.npz", "best_genome.json", "summary.json"} <= names
    # no test scores, no figures, no tracking store, no lock or empty log left in a finished run
    assert not names & {"test.json", "figures", ".swarmlab.lock", "swarmlab.log"}
    assert not (tmp_path / "outputs" / "mlflow.db").exists()
    summary = json.loads((run / "summary.json").read_text())
    assert summary["reporters"] == ["history", "checkpoint"] and "test" not in summary["best"]


def test_unknown_reporter_and_key_fail_in_one_line(tmp_path):
    r = run_cli([*TINY, "+reporter=nope"], cwd=tmp_path, timeout=300)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "reporter=nope" in r.stderr and "available" in r.stderr and "mlflow" in r.stderr
    r = run_cli([*TINY, "+reporter.history.every=2"], cwd=tmp_path, timeout=300)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "reporter.history.every" in r.stderr
    assert not (tmp_path / "outputs").exists()


class Recorder:
    """A reporter that records the hooks it saw (for the set's ordering and error rules)."""

    def __init__(self, name, order, log, fail_close=False):
        self.name, self.order, self.log, self.fail_close = name, order, log, fail_close

    def __getattr__(self, hook):
        if not hook.startswith("on_"):
            raise AttributeError(hook)

        def record(*args):
            self.log.append((self.name, hook))
            if hook == "on_close" and self.fail_close:
                raise RuntimeError("close failed")
        return record


def test_reporter_set_runs_hooks_in_order_and_closes_every_reporter():
    from swarmlab.run.reporting import ReporterSet

    log = []
    rs = ReporterSet.__new__(ReporterSet)
    rs.names = ["b", "a", "c"]
    rs.reporters = [Recorder("a", 10, log), Recorder("b", 20, log, fail_close=True), Recorder("c", 90, log)]
    rs.epoch(None, {})
    assert log == [("a", "on_epoch"), ("b", "on_epoch"), ("c", "on_epoch")]
    log.clear()
    with pytest.raises(RuntimeError, match="close failed"):
        rs.close(None, "FINISHED")
    assert log == [("a", "on_close"), ("b", "on_close"), ("c", "on_close")]  # c still closed


def test_built_in_reporters_are_sorted_by_order():
    from swarmlab.core import assembly
    from swarmlab.run.reporting import ReporterSet

    cfg = assembly.compose(["reporter=[mlflow,figures,history,checkpoint,test]"])
    configs = assembly.component_configs(cfg)["reporter"]
    configs.pop("mlflow")  # its store would open
    rs = ReporterSet(configs)
    assert rs.names == ["history", "test", "figures", "checkpoint"]


FIT = '''
    from dataclasses import dataclass

    import numpy as np
    from numba import njit

    from swarmlab.core.contracts import Fitness
    from swarmlab.core.registry import fitnesses


    @dataclass
    class SpreadConfig:
        name: str = "spread"


    @fitnesses.register("spread", SpreadConfig)
    class Spread(Fitness):
        kernel_module = __name__
        n_features = 1

        def reduce(self, series):
            return series[..., 0].mean(axis=-1) * SCALE


    @njit(cache=True)
    def tick(p, x, y, hx, hy, n, out):
        out[0] = x[:n].std()


    SCALE = {scale}
'''
NAME = ("import sys; from swarmlab.core.assembly import compose; from swarmlab.run.naming import run_name; "
        "print(run_name(compose(sys.argv[1:]), sys.argv[1:]))")


def test_a_plugin_whose_code_changed_gets_another_run_name(tmp_path):
    import subprocess
    import sys

    d = tmp_path / "plug"
    d.mkdir()
    env = {**__import__("os").environ, "SWARMLAB_PLUGINS": str(d)}

    def name(*overrides):
        r = subprocess.run([sys.executable, "-c", NAME, *overrides], capture_output=True, text=True, env=env,
                           cwd=tmp_path, timeout=300)
        assert r.returncode == 0, r.stderr[-2000:]
        return r.stdout.strip()

    (d / "spread.py").write_text(textwrap.dedent(FIT.format(scale=1.0)))
    first = name("fitness=spread", "seed=2")
    builtin = name("seed=2")
    (d / "spread.py").write_text(textwrap.dedent(FIT.format(scale=2.0)))
    second = name("fitness=spread", "seed=2")
    assert first.startswith("symbolic-cmaes/s2/") and second.startswith("symbolic-cmaes/s2/")
    assert first != second  # the plugin's source is part of the hash
    assert builtin == name("seed=2") == "symbolic-cmaes/s2"  # a run of built-ins only: no plugin, no hash
