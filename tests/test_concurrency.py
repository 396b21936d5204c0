"""Many processes on one fresh SQLite store: every run recorded, the store still opens."""
import sqlite3
import subprocess
import sys

import pytest

from conftest import SMOKE

TINY = [*SMOKE, "+reporter=mlflow", "optimizer.popsize=4"]


@pytest.mark.slow
@pytest.mark.parametrize("trial", range(5))
def test_eight_plain_runs_at_once_on_a_fresh_store(tmp_path, trial):
    procs = [subprocess.Popen([sys.executable, "-m", "swarmlab", f"seed={s}", *TINY], cwd=tmp_path,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for s in range(8)]
    outs = [p.communicate(timeout=600) for p in procs]
    for p, (_, err) in zip(procs, outs):
        assert p.returncode == 0, err
        assert "Traceback" not in err, err
    db = tmp_path / "outputs" / "mlflow.db"
    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{db}")
    runs = client.search_runs(client.get_experiment_by_name("swarmlab").experiment_id)
    assert sorted(r.data.tags["seed"] for r in runs) == [str(s) for s in range(8)]
    assert all(r.info.status == "FINISHED" for r in runs), [r.info.status for r in runs]
    assert all(len(client.get_metric_history(r.info.run_id, "train/best")) == 1 for r in runs)
    with sqlite3.connect(db) as con:  # whole, fully migrated, no half-done migration left behind
        assert con.execute("pragma integrity_check").fetchone()[0] == "ok"
        tables = {t for (t,) in con.execute("select name from sqlite_master where type='table'")}
    assert not any(t.startswith("_alembic_tmp") for t in tables) and {"runs", "metrics"} <= tables
