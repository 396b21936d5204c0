"""Evaluators and launchers that spread work: the same fitnesses to the bit."""
import json

import numpy as np
import pytest

from conftest import SMOKE, run_cli
from helpers import episode_for
from swarmlab.core import registry

distributed = pytest.importorskip("distributed")


def test_dask_local_cluster_matches_local(tmp_path):
    ep, _ = episode_for(["world.ticks=300", "fitness.window=100"])
    genomes = list(np.random.default_rng(5).uniform(size=(10, 4)))
    local = registry.evaluators.build({"name": "local"}).evaluate(ep, genomes)
    dask = registry.evaluators.build({"name": "dask", "n_workers": 2})
    try:
        remote = dask.evaluate(ep, genomes)
        assert len(dask.client.scheduler_info()["workers"]) == 2
    finally:
        dask.close()
    assert np.array_equal(local.scores, remote.scores)
    assert np.array_equal(local.series, remote.series)


def test_submitit_local_sweep(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    r = run_cli(["-m", "seed=0,1", "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=5",
                 *SMOKE, "epochs=2", "optimizer.popsize=6"], cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr
    summaries = [json.loads(p.read_text()) for p in tmp_path.glob("outputs/sweeps/*/*/*/summary.json")]
    assert sorted(s["seed"] for s in summaries) == [0, 1]
