"""hydra/launcher=slurm (hydra_plugins/swarmlab_launcher): a job array whose jobs carry only
their overrides, run as SLURM would run them (a fake `sbatch` on PATH, then each array task's
own command with SLURM's environment), and requeue with resume through submitit's local
executor (its controller restarts a job that exits for a requeue)."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import SMOKE, run_cli

pytest.importorskip("hydra_plugins.hydra_submitit_launcher")

FAKE_SBATCH = """#!/bin/sh
# SLURM's sbatch stand-in: keep the script, answer as sbatch does
cp "$1" "{where}/sbatch-script"
echo "Submitted batch job 4242"
"""


def _fake_slurm(tmp_path: Path) -> Path:
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for name, text in (("sbatch", FAKE_SBATCH.format(where=tmp_path)), ("srun", "#!/bin/sh\nexit 1\n"),
                       ("sacct", "#!/bin/sh\nexit 0\n"), ("squeue", "#!/bin/sh\nexit 0\n")):
        (bin_dir / name).write_text(text)
        (bin_dir / name).chmod(0o755)
    return bin_dir


def _summary(root: Path, seed: int) -> dict:
    (path,) = [p for p in root.glob("**/summary.json") if json.loads(p.read_text())["seed"] == seed]
    return json.loads(path.read_text())


def _plain_run(tmp_path: Path, args: list[str]) -> dict:
    d = tmp_path / "plain"
    d.mkdir(exist_ok=True)
    r = run_cli(args, cwd=d, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    (path,) = d.glob("outputs/runs/*/*/summary.json")
    return json.loads(path.read_text())


@pytest.mark.slow
def test_a_slurm_array_of_small_jobs_runs_on_the_nodes_as_a_plain_run(tmp_path):
    """Submit 2 jobs to a fake sbatch (nothing compiled on the "login node"), then run both array
    tasks at once, as two nodes would, from a cold numba cache: one compiles while the other
    waits, both give the plain run's result."""
    bin_dir = _fake_slurm(tmp_path)
    cache = tmp_path / "cache"
    login = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}", SWARMLAB_CACHE_DIR=str(cache))
    login.pop("NUMBA_CACHE_DIR", None)
    sweep = tmp_path / "sweep"
    args = [*SMOKE, "epochs=2", "optimizer.popsize=6"]
    proc = subprocess.Popen([sys.executable, "-m", "swarmlab", "-m", "seed=0,1", "hydra/launcher=slurm",
                             f"hydra.sweep.dir={sweep}", *args], cwd=tmp_path, env=login,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    pickles = []
    try:
        for _ in range(3000):  # until submitit has put each task's pickle in its folder
            pickles = sorted(sweep.glob(".submitit/4242_*/4242_*_submitted.pkl"))
            if len(pickles) == 2 or proc.poll() is not None:
                break
            time.sleep(0.1)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        out = proc.communicate()[0].decode(errors="replace")
    assert len(pickles) == 2, out[-3000:]
    script = (tmp_path / "sbatch-script").read_text()
    assert "#SBATCH --array=0-1%2" in script and "submitit.core._submit" in script
    assert all(p.stat().st_size < 2000 for p in pickles)  # the job's overrides, not the launcher and Hydra's state
    (state,) = sweep.glob(".submitit/sweep-0.yaml")
    assert "seed=0" not in state.read_text()  # shared by the jobs: no job's own override in it
    assert not _markers(cache)  # no kernel compiled on the login node

    node = dict(login, SUBMITIT_EXECUTOR="slurm", SLURM_ARRAY_JOB_ID="4242", SLURM_NTASKS="1", SLURM_PROCID="0",
                SLURM_LOCALID="0", SLURM_NODEID="0", SLURM_JOB_NUM_NODES="1", SLURM_JOB_NODELIST="node1",
                NUMBA_CACHE_DIR=str(tmp_path / "login-node-cpu"))  # inherited from the login node: not used
    tasks = [subprocess.Popen([sys.executable, "-u", "-m", "submitit.core._submit", str(sweep / ".submitit" / "%j")],
                              cwd=tmp_path, env=dict(node, SLURM_JOB_ID=str(4243 + k), SLURM_ARRAY_TASK_ID=str(k)),
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT) for k in range(2)]
    outs = [t.communicate(timeout=900)[0].decode(errors="replace") for t in tasks]
    assert all(t.returncode == 0 for t in tasks), "\n".join(o[-2000:] for o in outs)
    assert len(_markers(cache)) == 1  # compiled once, in this CPU's folder
    assert not (tmp_path / "login-node-cpu").exists()
    for k in range(2):
        job = next(sweep.glob(f"{k}_*"))
        overrides = [str(o) for o in json.loads(json.dumps(_yaml(job / ".hydra" / "overrides.yaml")))]
        assert f"seed={k}" in overrides and "experiment=smoke" in overrides
        assert _yaml(job / ".hydra" / "hydra.yaml")["hydra"]["job"]["num"] == k
    plain = _plain_run(tmp_path, [*args, "seed=1"])
    job = _summary(sweep, 1)
    assert job["best"] == plain["best"] and job["best_genome"] == plain["best_genome"]


def _markers(cache: Path) -> list[Path]:
    """The kernels compiled into a cache (swarmlab.run.sweep.kernel_marker), less their locks."""
    return [p for p in cache.glob("numba/*/*/warm/*") if p.suffix != ".lock"]


def _yaml(path: Path):
    from omegaconf import OmegaConf

    return OmegaConf.to_container(OmegaConf.load(path))


def _task_pids(folder: Path) -> list[int]:
    """The submitit task processes (not their controller) that run the jobs of `folder`."""
    pids = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cmd = (proc / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"submitit.core._submit" in cmd and any(str(folder).encode() in c for c in cmd):
            pids.append(int(proc.name))
    return pids


@pytest.mark.slow
def test_a_job_requeued_on_its_time_limit_resumes_and_ends_as_an_uninterrupted_run(tmp_path):
    """hydra/launcher=slurm_local: the job gets submitit's time-out signal (USR2) after a few
    epochs; submitit takes it for a time limit (timeout_min <= 10 counts as timed out), calls
    the job's `checkpoint`, and the controller starts it again; the run resumes from its
    checkpoint in the same directory and ends with the uninterrupted run's result."""
    args = [*SMOKE, "epochs=40", "checkpoint_every=1", "optimizer.popsize=6", "seed=3"]
    sweep = tmp_path / "sweep"
    proc = subprocess.Popen([sys.executable, "-m", "swarmlab", "-m", "hydra/launcher=slurm_local",
                             "hydra.launcher.timeout_min=10", "hydra.launcher.signal_delay_s=0",
                             "hydra.launcher.max_num_timeout=1", f"hydra.sweep.dir={sweep}", *args], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        signalled = False
        for _ in range(6000):
            history = list(sweep.glob("0_*/history.jsonl"))
            if history and len(history[0].read_text().splitlines()) >= 3:
                before = history[0].read_text().splitlines()[:2]  # epochs 1-2, checkpointed
                pids = _task_pids(sweep / ".submitit")
                assert len(pids) == 1
                os.kill(pids[0], signal.SIGUSR2)
                signalled = True
                break
            if proc.poll() is not None:
                break
            time.sleep(0.05)
        out = proc.communicate(timeout=900)[0].decode(errors="replace")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert signalled and proc.returncode == 0, out[-3000:]
    logs = "".join(p.read_text() for p in sorted(sweep.glob(".submitit/*/*_log.*")))
    assert "this job is timed-out" in logs and "Requeued job" in logs and "(0 remaining timeouts)" in logs, logs[-3000:]
    run_dir = history[0].parent
    job = json.loads((run_dir / "summary.json").read_text())
    plain = _plain_run(tmp_path, args)
    epochs = [json.loads(x)["epoch"] for x in (run_dir / "history.jsonl").read_text().splitlines()]
    assert epochs == list(range(1, plain["epochs"] + 1))  # every epoch once
    assert (run_dir / "history.jsonl").read_text().splitlines()[:2] == before  # resumed, not run again (wall times)
    assert (job["epochs"], job["stop_reason"]) == (plain["epochs"], plain["stop_reason"])
    assert job["best"] == plain["best"] and job["best_genome"] == plain["best_genome"]


@pytest.mark.slow
def test_a_slurm_job_requeued_by_scontrol_resumes_from_its_checkpoint(tmp_path):
    """The SLURM side of requeue: the job (run with SLURM's environment) gets USR2 after a few
    epochs, submitit calls `scontrol requeue` (a fake one that records it) and exits; run again,
    as SLURM runs a requeued job, it resumes from its checkpoint to the plain run's result."""
    bin_dir = _fake_slurm(tmp_path)
    (bin_dir / "scontrol").write_text(f'#!/bin/sh\necho "$@" >> "{tmp_path}/scontrol-calls"\n')
    (bin_dir / "scontrol").chmod(0o755)
    env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    sweep = tmp_path / "sweep"
    args = [*SMOKE, "epochs=40", "checkpoint_every=1", "optimizer.popsize=6", "seed=5"]
    proc = subprocess.Popen([sys.executable, "-m", "swarmlab", "-m", "hydra/launcher=slurm",
                             "hydra.launcher.timeout_min=10", "hydra.launcher.max_num_timeout=1",
                             f"hydra.sweep.dir={sweep}", *args], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, start_new_session=True)
    pickle = sweep / ".submitit" / "4242" / "4242_submitted.pkl"
    try:
        for _ in range(3000):
            if pickle.exists() or proc.poll() is not None:
                break
            time.sleep(0.1)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        out = proc.communicate()[0].decode(errors="replace")
    assert pickle.exists(), out[-3000:]
    node = dict(env, SUBMITIT_EXECUTOR="slurm", SLURM_JOB_ID="4242", SLURM_NTASKS="1", SLURM_PROCID="0",
                SLURM_LOCALID="0", SLURM_NODEID="0", SLURM_JOB_NUM_NODES="1", SLURM_JOB_NODELIST="node1")
    command = [sys.executable, "-u", "-m", "submitit.core._submit", str(sweep / ".submitit" / "%j")]
    task = subprocess.Popen(command, cwd=tmp_path, env=node, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        for _ in range(6000):
            history = list(sweep.glob("0_*/history.jsonl"))
            if history and len(history[0].read_text().splitlines()) >= 3 or task.poll() is not None:
                break
            time.sleep(0.05)
        before = history[0].read_text().splitlines()[:2] if history else []
        assert task.poll() is None, task.communicate()[0].decode(errors="replace")[-3000:]
        task.send_signal(signal.SIGUSR2)  # SLURM's warning before the time limit (--signal=USR2@...)
        first = task.communicate(timeout=300)[0].decode(errors="replace")
    finally:
        if task.poll() is None:
            task.kill()
    assert (tmp_path / "scontrol-calls").read_text().split() == ["requeue", "4242"], first[-3000:]
    assert not (sweep / "0_checkpoint_every=1,epochs=40,experiment=smoke,optimizer.popsize=6,seed=5" /
                "summary.json").exists()
    again = subprocess.run(command, check=False, cwd=tmp_path, env=dict(node, SLURM_RESTART_COUNT="1"),
                           capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    run_dir = history[0].parent
    lines = (run_dir / "history.jsonl").read_text().splitlines()
    job = json.loads((run_dir / "summary.json").read_text())
    plain = _plain_run(tmp_path, args)
    assert [json.loads(x)["epoch"] for x in lines] == list(range(1, plain["epochs"] + 1)) and lines[:2] == before
    assert job["best"] == plain["best"] and job["best_genome"] == plain["best_genome"]
    assert (job["epochs"], job["stop_reason"]) == (plain["epochs"], plain["stop_reason"])


def _compose(overrides):
    from hydra import compose, initialize_config_dir

    from swarmlab.core import registry
    from swarmlab.core.paths import conf_dir

    registry.load_components()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        return compose("config", overrides=list(overrides), return_hydra_config=True)


@pytest.mark.parametrize("launcher,compiled_here", [("basic", True), ("submitit_local", True), ("slurm_local", True),
                                                    ("slurm", False), ("submitit_slurm", False)])
def test_the_sweep_compiles_its_kernel_only_where_its_jobs_run(tmp_path, monkeypatch, launcher, compiled_here):
    """WarmKernels compiles before the jobs on this machine for launchers that run them here, and
    leaves SLURM's jobs to compile on their nodes (warm_on_node); either marks the kernel done."""
    from swarmlab.run import sweep

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cpu"))  # where the marker goes
    cfg = _compose([*SMOKE, f"hydra/launcher={launcher}"])
    assert sweep.runs_elsewhere(cfg) is not compiled_here
    sweep.WarmKernels().on_multirun_start(cfg)
    assert sweep.kernel_marker(cfg).exists() is compiled_here
    sweep.warm_on_node(cfg)
    assert sweep.kernel_marker(cfg).exists()
    other = _compose([*SMOKE, f"hydra/launcher={launcher}", "world.n_agents=7"])
    assert sweep.kernel_marker(other) != sweep.kernel_marker(cfg)  # another kernel, another marker
    assert sweep.kernel_marker(_compose([*SMOKE, "seed=9"])) == sweep.kernel_marker(_compose(SMOKE))  # same kernel
