"""Clusters started outside swarmlab: a `dask scheduler` and `dask worker` processes of their own,
in a working directory without ./plugins, and dask-jobqueue's job cluster (the SLURM path run
as local processes). Plugins reach the workers through the evaluator, failures end in one line."""
import json
import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import ROOT, SMOKE, run_cli
from helpers import episode_for

from swarmlab.core import registry
from swarmlab.core.errors import ConfigError

distributed = pytest.importorskip("distributed")


def _worker_env() -> dict:
    """A worker's environment: swarmlab importable, no plugin directory anywhere."""
    env = {k: v for k, v in os.environ.items() if k not in ("SWARMLAB_PLUGINS", "PYTHONPATH")}
    env["PYTHONPATH"] = str(ROOT)
    return env


class Cluster:
    """`python -m dask scheduler` and `python -m dask worker` processes in `where`."""

    def __init__(self, where, workers=(2,)):
        self.where = where
        self.where.mkdir(parents=True, exist_ok=True)
        self.procs = []
        sched_file = where / "scheduler.json"
        self.scheduler = self._start(["scheduler", "--host", "127.0.0.1", "--port", "0",
                                      "--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(sched_file)])
        for _ in range(600):
            if sched_file.is_file() and sched_file.stat().st_size:
                try:
                    self.address = json.loads(sched_file.read_text())["address"]
                    break
                except ValueError:
                    pass
            time.sleep(0.1)
        else:
            raise RuntimeError("the scheduler did not start")
        self.workers = [self.add_worker(n) for n in workers]
        with distributed.Client(self.address, timeout=60) as c:
            c.wait_for_workers(len(self.workers), timeout=120)

    def _start(self, args):
        log = open(self.where / f"{args[0]}-{len(self.procs)}.log", "w")
        p = subprocess.Popen([sys.executable, "-m", "dask", *args], cwd=self.where, env=_worker_env(),
                             stdout=log, stderr=subprocess.STDOUT)
        self.procs.append(p)
        return p

    def add_worker(self, nthreads):
        return self._start(["worker", self.address, "--nthreads", str(nthreads), "--no-dashboard",
                            "--no-nanny", "--local-directory", str(self.where / "work")])

    def kill(self, proc):
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)

    def n_workers(self):
        with distributed.Client(self.address, timeout=30) as c:
            return len(c.scheduler_info(n_workers=-1)["workers"])

    def close(self):
        for p in reversed(self.procs):
            if p.poll() is None:
                p.terminate()
        for p in self.procs:
            try:
                p.wait(30)
            except subprocess.TimeoutExpired:
                p.kill()


@pytest.fixture
def cluster(tmp_path):
    c = Cluster(tmp_path / "cluster")
    yield c
    c.close()


def _first_fitness(run_root):
    return json.loads(next(run_root.glob("outputs/runs/*/*/history.jsonl")).read_text().splitlines()[0])["train/fitness"]


def test_a_plugin_component_on_workers_started_by_hand(tmp_path, cluster):
    """fitness=aggregation (plugins/) against an external scheduler whose worker has no plugin
    path: the evaluator ships the plugins; the fitnesses are the local evaluator's to the bit."""
    args = [*SMOKE, "fitness=aggregation", "optimizer.popsize=6"]
    env = {"SWARMLAB_PLUGINS": str(ROOT / "plugins")}
    fitness = {}
    for name, extra in (("local", []), ("dask", ["evaluator=dask", f"evaluator.address={cluster.address}"])):
        d = tmp_path / name
        d.mkdir()
        r = run_cli([*args, *extra], cwd=d, env=env, timeout=600)
        assert r.returncode == 0, r.stderr[-2000:]
        fitness[name] = _first_fitness(d)
    assert fitness["dask"] == fitness["local"]
    from swarmlab import cache_root

    assert list(cache_root().glob("plugins/*/aggregation.py"))  # shipped to the worker, not found by it


def test_every_worker_thread_gets_a_chunk(cluster):
    ep, _ = episode_for(["world.ticks=100", "fitness.window=50"])
    genomes = list(np.random.default_rng(3).uniform(size=(8, 4)))
    local = registry.evaluators.build({"name": "local"}).evaluate(ep, genomes)
    dask = registry.evaluators.build({"name": "dask", "address": cluster.address})
    try:
        assert dask._n_chunks() == 2  # one 2-thread worker: two chunks without evaluator.chunks
        remote = dask.evaluate(ep, genomes)
    finally:
        dask.close()
    assert np.array_equal(local.scores, remote.scores) and np.array_equal(local.series, remote.series)


def _closed_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_unreachable_scheduler_is_one_line_and_no_run_directory(tmp_path):
    t = time.monotonic()
    r = run_cli([*SMOKE, "evaluator=dask", f"evaluator.address=tcp://127.0.0.1:{_closed_port()}",
                 "evaluator.timeout=3"], cwd=tmp_path)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1, r.stderr[-2000:]
    assert "evaluator.address: no dask scheduler answers at tcp://127.0.0.1:" in lines[0]
    assert not (tmp_path / "outputs").exists()
    assert time.monotonic() - t < 120  # not a hang (the connect itself is refused at once)


def test_cluster_that_lost_all_workers_is_one_line(cluster):
    ep, _ = episode_for(["world.ticks=60", "fitness.window=30"])
    genomes = list(np.random.default_rng(0).uniform(size=(4, 4)))
    dask = registry.evaluators.build({"name": "dask", "address": cluster.address, "timeout": 3})
    try:
        for w in cluster.workers:
            cluster.kill(w)
        for _ in range(300):
            if not cluster.n_workers():
                break
            time.sleep(0.1)
        with pytest.raises(ConfigError, match="lost all its workers and none came back within evaluator.timeout = 3 s; "
                                              "1 of 1 chunks unfinished"):  # no worker left: one chunk
            dask.evaluate(ep, genomes)
    finally:
        dask.close()


def test_all_workers_lost_through_the_command_line_is_one_line_and_resumable(tmp_path, cluster):
    """`python -m swarmlab` against `dask scheduler` / `dask worker` processes; every worker killed
    mid-run: exit 2, one line naming the checkpoint's epoch and the command that resumes; that
    command, with a worker back, continues from that epoch."""
    run = tmp_path / "run"
    run.mkdir()
    args = [*SMOKE, "evaluator=dask", f"evaluator.address={cluster.address}", "evaluator.timeout=3",
            "epochs=100000", "checkpoint_every=2", "optimizer.popsize=6"]
    proc = subprocess.Popen([sys.executable, "-m", "swarmlab", *args], cwd=run, env=dict(os.environ),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        for _ in range(3000):  # until a few epochs (and so a checkpoint) are done
            history = list(run.glob("outputs/runs/*/*/history.jsonl"))
            if history and len(history[0].read_text().splitlines()) >= 5 or proc.poll() is not None:
                break
            time.sleep(0.1)
        assert proc.poll() is None, proc.stderr.read()[-2000:]
        for w in cluster.workers:
            cluster.kill(w)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    import re

    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert proc.returncode == 2 and len(lines) == 1, err[-3000:]
    line = lines[0]
    assert "lost all its workers and none came back within evaluator.timeout = 3 s" in line
    n = re.search(r"; (\d+) of (\d+) chunks unfinished", line)
    assert n and 1 <= int(n.group(1)) <= int(n.group(2)), line
    m = re.search(r"the run stopped at epoch (\d+) and can be resumed from its checkpoint at epoch (\d+) with: (.+)$", line)
    assert m, line
    stopped, held = int(m.group(1)), int(m.group(2))
    assert held >= 2 and held % 2 == 0 and stopped in (held, held + 1)
    run_dir = history[0].parent
    from swarmlab.run import checkpoints

    assert int(checkpoints.load(run_dir / "checkpoint.npz")["epoch"]) == held
    command = m.group(3).split()
    assert command[:3] == ["python", "-m", "swarmlab"] and f"hydra.run.dir={run_dir.absolute()}" in command
    cluster.workers.append(cluster.add_worker(1))  # a worker is back: resume for two more epochs
    r = run_cli([*[a for a in command[3:] if not a.startswith("epochs=")], f"epochs={held + 2}"], cwd=run,
                timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    epochs = [json.loads(x)["epoch"] for x in (run_dir / "history.jsonl").read_text().splitlines()]
    assert epochs == list(range(1, held + 3))  # epochs past the checkpoint run again, none twice
    assert json.loads((run_dir / "summary.json").read_text())["epochs"] == held + 2


def test_one_worker_killed_mid_epoch_is_survived(tmp_path):
    c = Cluster(tmp_path / "cluster", workers=(1, 1))
    try:
        ep, _ = episode_for(["world.ticks=1500", "fitness.window=100"])
        genomes = list(np.random.default_rng(1).uniform(size=(16, 4)))
        local = registry.evaluators.build({"name": "local"}).evaluate(ep, genomes)
        dask = registry.evaluators.build({"name": "dask", "address": c.address, "chunks": 8})
        try:
            dask.evaluate(ep, genomes[:2])  # both workers have compiled the kernel
            import threading

            killer = threading.Timer(0.5, c.kill, args=(c.workers[0],))
            killer.start()
            remote = dask.evaluate(ep, genomes)
            killer.join()
        finally:
            dask.close()
        assert np.array_equal(local.scores, remote.scores)
    finally:
        c.close()


def test_the_local_cluster_serves_no_dashboard_on_8787():
    """dashboard_address=None is not "off": the scheduler's HTTP server then takes the default
    port 8787 on every interface. The evaluator's LocalCluster binds it to loopback, port 0."""
    dask = registry.evaluators.build({"name": "dask", "n_workers": 1})
    try:
        sockets = dask.cluster.scheduler.http_server._sockets.values()
        bound = [s.getsockname()[:2] for s in sockets]
        assert bound and all(host == "127.0.0.1" and port != 8787 for host, port in bound), bound
    finally:
        dask.close()


def test_jobqueue_cluster_matches_local():
    """evaluator.cluster=jobqueue_local: dask-jobqueue's job scripts run as local processes, the
    path a SLURMCluster takes (one job per worker, the environment in the script)."""
    pytest.importorskip("dask_jobqueue")
    ep, _ = episode_for(["world.ticks=100", "fitness.window=50", "fitness=aggregation"])
    genomes = list(np.random.default_rng(2).uniform(size=(6, 4)))
    local = registry.evaluators.build({"name": "local"}).evaluate(ep, genomes)
    dask = registry.evaluators.build({"name": "dask", "cluster": "jobqueue_local", "n_workers": 2, "timeout": 120,
                                      "jobqueue": {"memory": "2GB"}})
    try:
        dask.client.wait_for_workers(2, timeout=120)
        assert sys.executable in dask.cluster.job_script()
        remote = dask.evaluate(ep, genomes)
    finally:
        dask.close()
    assert np.array_equal(local.scores, remote.scores)


def test_slurm_job_script_carries_the_environment():
    """A SLURM job's script sets what the worker needs itself: this Python, numba's threads
    and the shared numba cache (keyed per CPU model by every process that reads it)."""
    dask_jobqueue = pytest.importorskip("dask_jobqueue")
    from swarmlab.components.evaluators import DaskConfig, jobqueue_kwargs

    cfg = DaskConfig(cluster="slurm", threads_per_job=4, cache_dir="/cluster/numba cache",
                     jobqueue={"cores": 8, "memory": "16GB", "walltime": "01:00:00", "queue": "cpu"})
    cluster = dask_jobqueue.SLURMCluster(**jobqueue_kwargs(cfg))
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    assert "#SBATCH -p cpu" in script and "#SBATCH -t 01:00:00" in script
    assert "export NUMBA_NUM_THREADS=8" in script and "export SWARMLAB_CACHE_DIR='/cluster/numba cache'" in script
    assert sys.executable in script


# ------------------------------------------------------------------------------------ big sweeps
def _precompose(argv):
    from swarmlab.__main__ import precompose

    registry.load_components()  # as `main` does first: the groups' schemas
    precompose(argv)


def test_a_big_seed_sweep_validates_every_job():
    _precompose(["-m", "seed=range(0,3000)", *SMOKE])
    with pytest.raises(ConfigError, match=r"^job 2 \(seed=-5 experiment=smoke\): seed: expected a non-negative integer"):
        _precompose(["-m", "seed=0,1,-5", *SMOKE])
    with pytest.raises(ConfigError, match=r"^job 1 \(seed=abc experiment=smoke\): seed: .*abc"):
        _precompose(["-m", "seed=0,abc", *SMOKE])


@pytest.mark.parametrize("argv, job", [
    (["seed=0,1", "world.n_agents=10,0"], r"job 1 \(seed=0 world.n_agents=0 experiment=smoke\): world.n_agents"),
    (["spawns.validate_top=1,2", "spawns.per_epoch=0,1001"],
     r"job 1 \(spawns.validate_top=1 spawns.per_epoch=1001 experiment=smoke\): spawns.per_epoch"),
    # a group reads a top-level value: that job is composed and checked in full
    (["fitness.window=${epochs}", "epochs=30,100000"],
     r"job 1 \(fitness.window=\S+ epochs=100000 experiment=smoke\): fitness.window: expected at most"),
])
def test_the_bad_job_of_a_sweep_is_named(argv, job):
    with pytest.raises(ConfigError, match="^" + job):
        _precompose(["-m", *argv, *SMOKE])


def test_the_default_sweeper_is_the_basic_one_without_a_second_composition(tmp_path):
    r = run_cli(["-m", "seed=0,1,2", *SMOKE, f"hydra.sweep.dir={tmp_path / 'sweep'}"], cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    summaries = [json.loads(p.read_text()) for p in (tmp_path / "sweep").glob("*/summary.json")]
    assert sorted(s["seed"] for s in summaries) == [0, 1, 2]
    multirun = (tmp_path / "sweep" / "multirun.yaml").read_text()
    assert "hydra_plugins.swarmlab_sweeper.ValidatedBasicSweeper" in multirun


# --------------------------------------------------------------------------------- resource checks
def _hydra_compose(overrides):
    from hydra import compose, initialize_config_dir

    from swarmlab.core.paths import conf_dir

    registry.load_components()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        return compose("config", overrides=list(overrides), return_hydra_config=True)


BIG = ["world.n_agents=100000", "world.arena_size=120", "optimizer.popsize=1000", "world.ticks=20000",
       "fitness.window=100"]


@pytest.mark.parametrize("n, arena", [(12000, 42), (100000, 120)])
def test_large_swarms_are_not_refused(n, arena, cluster):
    from swarmlab.run import validate

    for extra in ([], ["evaluator=dask", f"evaluator.address={cluster.address}"]):
        cfg = _hydra_compose([f"world.n_agents={n}", f"world.arena_size={arena}", *extra])
        configs = validate.component_configs(cfg)
        validate.check_resources(configs, cfg)
    place = validate.capacity(configs, cfg)
    assert place["cores"] == 2 and place["where"].startswith(f"the dask cluster at {cluster.address}")


def test_resources_are_judged_where_the_work_runs():
    from swarmlab.run import validate

    with pytest.raises(ConfigError, match=r"(cores of|GB of memory;) this machine .*check_resources=false runs it"):
        validate.preflight(_hydra_compose(BIG))
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    cfg = _hydra_compose([*BIG, "optimizer.popsize=10000", "hydra/launcher=slurm", "hydra.launcher.cpus_per_task=64",
                          "hydra.launcher.mem_gb=1000"])
    with pytest.raises(ConfigError, match=r"on 64 cores of a SLURM node of hydra.launcher.cpus_per_task = 64"):
        validate.check_resources(validate.component_configs(cfg), cfg)
    cfg = _hydra_compose([*BIG, "evaluator=dask", "evaluator.cluster=slurm", "evaluator.n_workers=500",
                          "+evaluator.jobqueue={cores: 64, memory: 256GB}"])
    place = validate.capacity(validate.component_configs(cfg), cfg)
    assert place["cores"] == 500 * 64 and place["task_memory"] == 256e9 / 64  # 64 one-thread chunks a job


def test_check_resources_false_skips_the_check(tmp_path):
    from swarmlab.run import validate

    validate.preflight(_hydra_compose([*BIG, "check_resources=false"]))
    r = run_cli([*SMOKE, "check_resources=maybe"], cwd=tmp_path)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "check_resources" in lines[0], r.stderr[-2000:]
    assert not (tmp_path / "outputs").exists()


# ----------------------------------------------------------------------------------------- tracking
MOUNTS = """/dev/sda1 / ext4 rw 0 0
server:/export/home /users nfs4 rw 0 0
/dev/sdb1 /users/local ext4 rw 0 0
"""


def test_the_filesystem_of_a_store_is_found():
    from pathlib import Path

    from swarmlab.run.validate import NETWORK_FILESYSTEMS, filesystem_type

    assert filesystem_type(Path("/users/me/outputs"), MOUNTS) == "nfs4" in NETWORK_FILESYSTEMS
    assert filesystem_type(Path("/users/local/outputs"), MOUNTS) == "ext4"
    assert filesystem_type(Path("/tmp/x"), MOUNTS) == "ext4"
    assert filesystem_type(Path("/homework"), MOUNTS) == "ext4"  # a prefix of the name is not a mount above it


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.mark.slow
def test_runs_and_a_sweep_log_to_a_tracking_server(tmp_path):
    """An `mlflow server` process as the store of two plain runs and a 4-job sweep."""
    import urllib.request

    pytest.importorskip("mlflow")
    port = _free_port()
    log = open(tmp_path / "server.log", "w")  # noqa: SIM115 -- the server's whole life
    server = subprocess.Popen([sys.executable, "-m", "mlflow", "server", "--host", "127.0.0.1", "--port", str(port),
                               "--backend-store-uri", f"sqlite:///{tmp_path / 'server.db'}",
                               "--default-artifact-root", str(tmp_path / "artifacts"), "--workers", "1"],
                              cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    uri = f"http://127.0.0.1:{port}"
    try:
        for _ in range(600):
            try:
                urllib.request.urlopen(f"{uri}/health", timeout=2)
                break
            except OSError:
                time.sleep(0.2)
        else:
            pytest.fail("the mlflow server did not start: " + (tmp_path / "server.log").read_text()[-2000:])
        track = ["+reporter=mlflow", f"reporter.mlflow.tracking_uri={uri}", "reporter.mlflow.experiment_name=cluster"]
        for seed in (0, 1):
            r = run_cli([*SMOKE, *track, f"seed={seed}"], cwd=tmp_path, timeout=600)
            assert r.returncode == 0, r.stderr[-2000:]
        r = run_cli(["-m", "seed=2,3,4,5", *SMOKE, *track], cwd=tmp_path, timeout=600)
        assert r.returncode == 0, r.stderr[-2000:]
        from mlflow.tracking import MlflowClient

        client = MlflowClient(tracking_uri=uri)
        exp = client.get_experiment_by_name("cluster")
        runs = client.search_runs([exp.experiment_id])
        children = [r for r in runs if "mlflow.parentRunId" in r.data.tags]
        assert sorted(int(r.data.params["seed"]) for r in runs if "seed" in r.data.params) == [0, 1, 2, 3, 4, 5]
        assert len(children) == 4 and len({r.data.tags["mlflow.parentRunId"] for r in children}) == 1
        assert not (tmp_path / "outputs" / "mlflow.db").exists()  # nothing went to the local SQLite store
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(60)
        log.close()
