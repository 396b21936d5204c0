"""Hydra's whole sweep grammar, its launchers and sweepers, end to end (lightning-hydra-template style)."""
import json
import shutil

import pytest

from conftest import ROOT, SMOKE, run_cli, smoke_settings

TINY = [*SMOKE, "+reporter=mlflow"]  # the sweeps are tracked


def store(tmp_path):
    from mlflow.tracking import MlflowClient

    c = MlflowClient(f"sqlite:///{tmp_path / 'outputs' / 'mlflow.db'}")
    runs = c.search_runs(c.get_experiment_by_name("swarmlab").experiment_id)
    parents = [x for x in runs if x.data.tags.get("sweep") == "parent"]
    children = [x for x in runs if "mlflow.parentRunId" in x.data.tags]
    return runs, parents, children


def summaries(tmp_path):
    return [json.loads(p.read_text()) for p in tmp_path.glob("outputs/sweeps/*/*/*/summary.json")]


def test_range_sweep_records_one_parent_and_a_child_per_job(tmp_path):
    r = run_cli(["-m", "seed=range(0,3)", "optimizer.popsize=4", *TINY], cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert sorted(s["seed"] for s in summaries(tmp_path)) == [0, 1, 2]
    runs, parents, children = store(tmp_path)
    assert len(parents) == 1 and len(children) == 3 and len(runs) == 4
    assert all(x.info.status == "FINISHED" for x in runs)


def test_every_experiment_preset_runs(tmp_path):
    """`experiment=glob(*)`: every preset, built-in and plugin, smoke-runs as one sweep."""
    r = run_cli(["-m", "experiment=glob(*)", *smoke_settings()], cwd=tmp_path,
                env={"SWARMLAB_PLUGINS": str(ROOT / "plugins")})
    assert r.returncode == 0, r.stderr[-2000:]
    presets = sorted(p.stem for p in (ROOT / "conf" / "experiment").glob("*.yaml"))
    presets += sorted(p.stem for p in (ROOT / "plugins" / "conf" / "experiment").glob("*.yaml"))
    ran = sorted(s["components"]["controller"] + "/" + s["components"]["fitness"] for s in summaries(tmp_path))
    assert len(ran) == len(presets) >= 5
    assert "snn/aggregation" in ran and "symbolic/circliness" in ran


@pytest.mark.parametrize("args,needle", [
    (["world.n_agents=10,0"], "job 1 (world.n_agents=0"),
    (["controller=symbolic,snn"], "job 1 (controller=snn"),
    (["seed=range(0,3)", "sensor.fov=0.5,7"], "job 1 (seed=0 sensor.fov=7"),
    (["experiment=glob(paper_*)", "optimizer.popsize=5"], "optimizer.popsize"),
])
def test_a_bad_job_fails_before_any_job_runs(tmp_path, args, needle):
    tiny = smoke_settings() if any(a.startswith("experiment=") for a in args) else TINY  # the slot is taken
    r = run_cli(["-m", *args, *tiny], cwd=tmp_path)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and needle in lines[0], r.stderr[-2000:]
    assert not (tmp_path / "outputs").exists()  # no job ran, no directory, no store


def test_sweep_syntax_without_multirun_is_one_line(tmp_path):
    r = run_cli(["seed=range(0,3)", *TINY], cwd=tmp_path)
    assert r.returncode == 2 and "needs -m" in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.fixture(scope="module")
def submitit_results(tmp_path_factory):
    """The same plugin sweep through hydra-submitit-launcher and through swarmlab's launcher
    (hydra/launcher=slurm's jobs, run by submitit's local executor)."""
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    out = {}
    for launcher in ("submitit_local", "slurm_local"):
        tmp_path = tmp_path_factory.mktemp(launcher)
        (tmp_path / "plugins").mkdir()
        shutil.copy(ROOT / "plugins" / "aggregation.py", tmp_path / "plugins" / "aggregation.py")
        r = run_cli(["-m", "seed=0,1", "fitness=aggregation", f"hydra/launcher={launcher}",
                     "hydra.launcher.timeout_min=5", "optimizer.popsize=4", *TINY], cwd=tmp_path, timeout=600)
        assert r.returncode == 0, r.stderr[-3000:]
        out[launcher] = (tmp_path, r)
    return out


@pytest.mark.parametrize("launcher", ["submitit_local", "slurm_local"])
def test_submitit_sweep_from_a_checkout_with_plugins(submitit_results, launcher):
    tmp_path, r = submitit_results[launcher]
    s = summaries(tmp_path)
    assert sorted(x["seed"] for x in s) == [0, 1] and {x["components"]["fitness"] for x in s} == {"aggregation"}
    runs, parents, children = store(tmp_path)
    assert len(parents) == 1 and len(children) == 2 and all(x.info.status == "FINISHED" for x in runs)
    assert "sweep of 2 runs" in r.stdout  # the sweep's summary table, from the jobs' returns and directories


def test_the_slurm_launcher_gives_what_hydra_submitit_gives(submitit_results):
    """Each job composed on its node from its overrides: the same runs, scores, MLflow children."""
    def results(launcher):
        tmp_path, _ = submitit_results[launcher]
        by_seed = {x["seed"]: (x["best"], x["best_genome"], x["epochs"], x["components"]) for x in summaries(tmp_path)}
        _, _, children = store(tmp_path)
        logged = sorted((c.data.params.get("seed"), c.data.metrics.get("best/train"), c.data.tags.get("mlflow.runName"))
                        for c in children)
        jobs = sorted(p.parent.parent.name for p in tmp_path.glob("outputs/sweeps/*/*/*/.hydra/overrides.yaml"))
        return by_seed, logged, jobs

    assert results("slurm_local") == results("submitit_local")


def test_optuna_sweep_six_trials(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_optuna_sweeper")
    r = run_cli(["-m", "hydra/sweeper=cmaes_search", "hydra.sweeper.n_trials=6", *TINY, "epochs=2"],
                cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    runs, parents, children = store(tmp_path)
    assert len(parents) == 1 and len(children) == 6 and len(runs) == 7
    assert all(x.info.status == "FINISHED" for x in runs)
    sigmas = {x.data.params["optimizer.sigma0"] for x in children}
    assert len(sigmas) == 6  # Optuna drew a new sigma0 per trial
    assert all(x.data.tags["objective"] == "train" for x in children)  # no validation set: auto is train
    assert all(x.data.metrics["objective"] == x.data.metrics["best/train"] for x in children)
    best = max(x.data.metrics["objective"] for x in children)
    assert best == max(x.data.metrics["train/best_so_far"] for x in children)
    optimization = next(tmp_path.glob("outputs/sweeps/*/*/optimization_results.yaml")).read_text()
    assert f"{best:.6f}"[:6] in optimization  # Optuna saw what each trial's task returned
    # the study on the parent run
    from mlflow.tracking import MlflowClient

    (parent,) = parents
    c = MlflowClient(f"sqlite:///{tmp_path / 'outputs' / 'mlflow.db'}")
    parent = c.get_run(parent.info.run_id)
    params = parent.data.params
    assert params["study.objective"] == "train" and params["study.direction"] == "maximize"
    assert params["study.trials"] == "6" and {"best.optimizer.sigma0", "best.optimizer.popsize"} <= set(params)
    assert parent.data.metrics["best_value"] == pytest.approx(best)
    assert {"study/trials.json", "study/trials.csv"} <= {a.path for a in c.list_artifacts(parent.info.run_id, "study")}
    trials = json.loads(open(c.download_artifacts(parent.info.run_id, "study/trials.json", str(tmp_path))).read())
    assert len(trials["run_id"]) == 6 and max(trials["objective_value"]) == pytest.approx(best)


def test_a_crashed_sweep_leaves_no_run_running(tmp_path):
    plugins = tmp_path / "plugins"
    plugins.mkdir()
    (plugins / "boom.py").write_text('''
from dataclasses import dataclass
from numba import njit
from swarmlab.core.contracts import Fitness
from swarmlab.core.registry import fitnesses

@dataclass
class BoomConfig:
    name: str = "boom"
    window: int = 30

@fitnesses.register("boom", BoomConfig)
class Boom(Fitness):
    kernel_module = __name__
    n_features = 1
    def reduce(self, series):
        if len(series) > 1:  # a population, not the warm-up's single episode
            raise RuntimeError("boom")
        return series[..., 0].mean(axis=-1)

@njit(cache=True)
def tick(p, x, y, hx, hy, n, out):
    out[0] = 0.0
''')
    r = run_cli(["-m", "seed=0,1", "fitness=boom", "optimizer.popsize=4", *TINY], cwd=tmp_path)
    assert r.returncode != 0
    runs, parents, children = store(tmp_path)
    assert len(parents) == 1 and parents[0].info.status == "FAILED"
    assert children and all(x.info.status == "FAILED" for x in children)
