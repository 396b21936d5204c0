"""Outputs are whole: history lines on a full disk, atomic files with the usual permissions, pycma's logs."""
import errno
import json
import os
import stat

import pytest

from conftest import SMOKE, smoke_settings
from helpers import compose_cfg
from swarmlab.run import experiment, rundir
from swarmlab.core.errors import ConfigError
from swarmlab.core.files import LineLog, atomic_write_json

TINY = [*SMOKE, "optimizer.popsize=6", "checkpoint_every=1"]


def usual_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


class HalfThenFull:
    """A file that takes half of the first write it fails on, then reports a full disk."""

    def __init__(self, real, fail_at):
        self.real, self.fail_at, self.calls = real, fail_at, 0

    def write(self, data):
        self.calls += 1
        if self.calls >= self.fail_at:
            self.real.write(bytes(data)[: len(data) // 2])
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "history.jsonl")
        return self.real.write(data)

    def __getattr__(self, name):
        return getattr(self.real, name)


def test_a_line_that_cannot_be_written_whole_is_taken_back(tmp_path):
    log = LineLog(tmp_path / "h.jsonl")
    log.write('{"epoch": 1}')
    log.file = HalfThenFull(log.file, fail_at=1)
    with pytest.raises(OSError):
        log.write('{"epoch": 2, "a long line": "' + "x" * 100 + '"}')
    log.close()
    assert (tmp_path / "h.jsonl").read_text() == '{"epoch": 1}\n'


def test_disk_full_mid_run_is_one_line_and_the_run_resumes(tmp_path, monkeypatch):
    cfg = compose_cfg(TINY + ["epochs=5"])
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    real_init = LineLog.__init__

    def full_at_third_line(self, path):
        real_init(self, path)
        self.file = HalfThenFull(self.file, fail_at=3)

    monkeypatch.setattr(LineLog, "__init__", full_at_third_line)
    with pytest.raises(ConfigError) as info:
        experiment.run(cfg, run_dir)
    msg = str(info.value)
    assert "\n" not in msg and "No space left on device" in msg and "resume with: " in msg
    assert "checkpoint holds epoch 2" in msg
    lines = (run_dir / "history.jsonl").read_text().splitlines(keepends=True)
    assert [json.loads(x)["epoch"] for x in lines] == [1, 2] and all(x.endswith("\n") for x in lines)
    assert not list(run_dir.glob(".*.tmp"))

    monkeypatch.undo()
    summary = experiment.run(cfg, run_dir)  # space freed: the same call continues from the checkpoint
    assert summary["epochs"] == 5
    assert [json.loads(x)["epoch"] for x in (run_dir / "history.jsonl").read_text().splitlines()] == [1, 2, 3, 4, 5]


def test_repair_history_keeps_whole_records_up_to_the_checkpoint(tmp_path):
    h = tmp_path / "history.jsonl"
    h.write_text('{"epoch": 1}\n{"epoch": 2}\n{"epoch": 3}\n{"epo')
    rundir.repair_history(h, 2)
    assert h.read_text() == '{"epoch": 1}\n{"epoch": 2}\n'
    h.write_text('{"epoch": 1}\n{"epo')
    rundir.repair_history(h, 5)
    assert h.read_text() == '{"epoch": 1}\n'


def test_outputs_have_the_usual_permissions(tmp_path):
    from swarmlab.snn.network import Network

    atomic_write_json(tmp_path / "a.json", {"x": 1})
    Network.template(2, 4).save(tmp_path / "best_network.json")
    for name in ("a.json", "best_network.json"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == usual_mode(), name
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "best_network.json"]


def test_snn_run_outputs_share_one_mode(tmp_path):
    cfg = compose_cfg(["experiment=paper_snn", *smoke_settings(), "optimizer.population_size=6", "spawns.test=1..2"])
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    experiment.run(cfg, run_dir)
    modes = {p.name: stat.S_IMODE(p.stat().st_mode) for p in run_dir.iterdir() if p.is_file() and p.name != rundir.LOCK}
    assert {"best_network.json", "best_genome.json", "history.jsonl", "checkpoint.npz", "summary.json",
            "test.json"} <= set(modes)
    assert set(modes.values()) == {usual_mode()}, modes


def test_pycma_logs_land_in_outcmaes(tmp_path):
    cfg = compose_cfg(TINY + ["epochs=3"])
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    experiment.run(cfg, run_dir)
    logs = run_dir / "outcmaes"
    assert {"fit.dat", "xmean.dat", "stddev.dat"} <= {p.name for p in logs.iterdir()}
    rows = [ln for ln in (logs / "fit.dat").read_text().splitlines() if not ln.startswith("%")]
    assert len(rows) >= 3
    assert not [p for p in run_dir.iterdir() if p.name.startswith("outcmaes") and p.name != "outcmaes"]
