"""Time from `python -m swarmlab -m ...` to the first job handed to SLURM, for a big sweep.

    python bench/bench_sweep_submit.py [--jobs 10000 ...] [--what slurm|local|validate]
                                       [--launcher swarmlab|submitit|both] [--checkout DIR]

A fake `sbatch` (and `srun`) on PATH records when it is first called (and answers as sbatch does), so no
cluster is needed: what is timed is swarmlab's own work before submitting (parsing,
expanding, validating every job) plus Hydra's and submitit's. The sweep is `seed=range(0, JOBS)`
over `experiment=smoke` with `hydra/launcher=slurm`; the process is stopped at the first
submission. `--launcher` picks the engine behind `hydra/launcher=slurm`: swarmlab's
(hydra_plugins/swarmlab_launcher: each job carries its overrides) or hydra-submitit-launcher's
(each job carries the pickled launcher and Hydra's state), with the same settings and the same
fake sbatch; `both` times one after the other. `--checkout DIR` runs another checkout's swarmlab (e.g. the previous version, from
`git worktree add` or `git archive`) for a before / after figure on the same machine.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUBMITIT = "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"  # hydra-submitit-launcher's
LAUNCHERS = {"swarmlab": [],  # conf/hydra/launcher/slurm.yaml's own target
             "submitit": [f"hydra.launcher._target_={SUBMITIT}"]}

FAKE_SBATCH = """#!/bin/sh
# stands in for SLURM's sbatch: note the first call, answer like sbatch
[ -f "{stamp}" ] || {{ date +%s.%N > "{stamp}.tmp" && mv "{stamp}.tmp" "{stamp}"; }}
echo "Submitted batch job 4242"
"""


def first_submission(checkout: Path, jobs: int, extra: list[str], limit: float) -> float | None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        stamp = tmp / "first_sbatch"
        bin_dir = tmp / "bin"
        bin_dir.mkdir()
        sbatch = bin_dir / "sbatch"
        sbatch.write_text(FAKE_SBATCH.format(stamp=stamp))
        sbatch.chmod(0o755)
        srun = bin_dir / "srun"  # submitit looks for it before submitting; never called here
        srun.write_text("#!/bin/sh\nexit 1\n")
        srun.chmod(0o755)
        env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}", PYTHONPATH=str(checkout))
        cmd = [sys.executable, "-m", "swarmlab", "-m", f"seed=range(0,{jobs})", "experiment=smoke",
               "hydra/launcher=slurm", f"hydra.sweep.dir={tmp / 'sweep'}", *extra]
        start = time.time()
        proc = subprocess.Popen(cmd, cwd=tmp, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                start_new_session=True)
        try:
            while time.time() - start < limit and not stamp.exists() and proc.poll() is None:
                time.sleep(0.05)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        if not stamp.exists():
            err = proc.stderr.read().decode(errors="replace").strip().splitlines()[-3:] if proc.stderr else []
            print(f"  no submission within {limit:g} s (exit {proc.returncode}): {' | '.join(err)}")
            return None
        return float(stamp.read_text()) - start


def first_job(checkout: Path, jobs: int, extra: list[str], limit: float) -> float | None:
    """The basic launcher (jobs one after another on this machine): until the first job's
    directory holds its config (Hydra writes `.hydra/` as the job starts)."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        env = dict(os.environ, PYTHONPATH=str(checkout))
        cmd = [sys.executable, "-m", "swarmlab", "-m", f"seed=range(0,{jobs})", "experiment=smoke",
               f"hydra.sweep.dir={tmp / 'sweep'}", *extra]
        start = time.time()
        proc = subprocess.Popen(cmd, cwd=tmp, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)
        seen = None
        try:
            while time.time() - start < limit and proc.poll() is None:
                if list((tmp / "sweep").glob("*/.hydra")):
                    seen = time.time() - start
                    break
                time.sleep(0.05)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        return seen


def validation_only(checkout: Path, jobs: int, extra: list[str]) -> float:
    """swarmlab's own part alone: parse, expand and validate every job (`precompose`), in a
    process of its own (imports and the component registry included)."""
    code = ("import sys, time; t = time.perf_counter(); from swarmlab.__main__ import precompose; "
            "from swarmlab.core.registry import load_components; load_components(); "
            f"precompose(['-m', 'seed=range(0,{jobs})', 'experiment=smoke', *{extra!r}]); "
            "print(time.perf_counter() - t)")
    out = subprocess.run([sys.executable, "-c", code], cwd=tempfile.gettempdir(), capture_output=True, text=True,
                         env=dict(os.environ, PYTHONPATH=str(checkout)), check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, nargs="+", default=[10000])
    ap.add_argument("--launcher", choices=("swarmlab", "submitit", "both"), default="swarmlab",
                    help="--what slurm: the engine behind hydra/launcher=slurm")
    ap.add_argument("--checkout", type=Path, default=ROOT)
    ap.add_argument("--limit", type=float, default=600.0, help="give up after this many seconds")
    ap.add_argument("--extra", nargs="*", default=[], help="more overrides for every job")
    ap.add_argument("--what", choices=("slurm", "local", "validate"), default="slurm",
                    help="slurm: to the first sbatch (hydra/launcher=slurm); local: to the first job's start "
                         "(the basic launcher); validate: swarmlab's validation of every job alone")
    args = ap.parse_args()
    checkout = args.checkout.resolve()
    launchers = ("swarmlab", "submitit") if args.launcher == "both" else (args.launcher,)
    for jobs in args.jobs:
        for launcher in launchers if args.what == "slurm" else ("",):
            if args.what == "validate":
                t = validation_only(checkout, jobs, args.extra)
                label = "validated"
            elif args.what == "local":
                t = first_job(checkout, jobs, args.extra, args.limit)
                label = "first job started"
            else:
                t = first_submission(checkout, jobs, [*LAUNCHERS[launcher], *args.extra], args.limit)
                label = f"{launcher} launcher: first submission"
            if t is not None:
                print(f"{jobs} jobs ({checkout}, --what {args.what}): {label} after {t:.1f} s "
                      f"({t / jobs * 1e3:.2f} ms a job)", flush=True)
            else:
                print(f"{jobs} jobs ({checkout}, --what {args.what}): {label}: none within {args.limit:g} s",
                      flush=True)


if __name__ == "__main__":
    main()
