"""Quality diversity: MAP-Elites against pyribs' own scheduler on a toy problem, exact resumes of
every option, the archive a run leaves, and the discover presets end to end at tiny budgets."""
import json
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import run_cli
from swarmlab.components import archive as archive_files
from swarmlab.components.optimizers.qd import _seeds
from swarmlab.core import registry
from swarmlab.core.errors import ConfigError

pytest.importorskip("ribs")

TOY_NAMES = ("m0", "m1")


def toy(x: np.ndarray):
    """Sphere fitness (higher is better) and the first two genes as the measures."""
    x = np.asarray(x, dtype=float)
    return -np.sum((x - 0.3) ** 2, axis=1), x[:, :2].copy()


def toy_context(n_genes=4):
    controller = SimpleNamespace(n_genes=n_genes, genome_to_json=lambda g: {"genome": [float(v) for v in g]})
    descriptor = SimpleNamespace(names=TOY_NAMES, ranges=((0.0, 1.0), (0.0, 1.0)))
    return controller, descriptor


def build(cfg: dict, seed=7):
    controller, descriptor = toy_context()
    return registry.optimizers.build(cfg, controller=controller, seed=seed, descriptor=descriptor)


def drive(opt, epochs):
    for _ in range(epochs):
        genomes = opt.ask()
        f, m = toy(np.array(genomes))
        opt.tell(genomes, f, m)


def test_map_elites_fills_the_archive_as_pyribs_own_scheduler_does():
    from ribs.archives import GridArchive
    from ribs.emitters import GaussianEmitter
    from ribs.schedulers import Scheduler

    cfg = {"name": "map_elites", "bins": [8, 8], "batch_size": 30, "emitters": 1, "sigma": 0.1}
    opt = build(cfg, seed=7)
    drive(opt, 12)

    # the same search written straight against pyribs, from the same seeds
    s_archive, _, s_emitter = _seeds(7, 3)
    archive = GridArchive(solution_dim=4, dims=[8, 8], ranges=[(0, 1), (0, 1)], seed=s_archive)
    initial = np.random.default_rng(s_emitter).uniform(0, 1, size=(1, 30, 4))[0]
    emitter = GaussianEmitter(archive, sigma=0.1, initial_solutions=initial, bounds=[(0, 1)] * 4, batch_size=30,
                              seed=s_emitter)
    scheduler = Scheduler(archive, [emitter])
    for _ in range(12):
        x = scheduler.ask()
        scheduler.tell(*toy(x))

    ours = opt.archive_table()
    theirs = archive.data(["solution", "objective", "measures", "index"])
    order = np.argsort(theirs["index"])
    assert np.array_equal(ours["cells"], theirs["index"][order])
    assert np.array_equal(ours["fitness"], theirs["objective"][order])
    assert np.array_equal(ours["descriptors"], theirs["measures"][order])
    assert [g["genome"] for g in ours["genomes"]] == theirs["solution"][order].tolist()
    assert opt.best[1] == archive.best_elite["objective"]
    # and it did search: more than the first batch's cells, the best near the optimum
    assert len(ours["cells"]) > 20 and opt.best[1] > -0.05


@pytest.mark.parametrize("cfg", [
    {"name": "map_elites", "batch_size": 20, "bins": [6, 6]},
    {"name": "cma_me", "batch_size": 20, "emitters": 2, "bins": [6]},
    {"name": "cma_mae", "batch_size": 20, "emitters": 2, "bins": [6, 6]},
    {"name": "novelty", "batch_size": 20, "bins": [6, 6], "novelty_threshold": 0.1, "k_neighbors": 3},
], ids=lambda c: c["name"])
def test_resume_from_plain_state_is_bit_exact(cfg):
    straight = build(cfg)
    drive(straight, 4)
    state = straight.state()
    _assert_plain(state)
    drive(straight, 4)
    resumed = build(cfg, seed=123)  # the state carries everything, the seed included
    resumed.restore(state)
    drive(resumed, 4)
    a, b = straight.archive_table(), resumed.archive_table()
    for k in ("cells", "fitness", "descriptors"):
        assert np.array_equal(a[k], b[k]), k
    assert a["genomes"] == b["genomes"]
    assert straight.best[1] == resumed.best[1]
    assert [g.tolist() for g in straight.ask()] == [g.tolist() for g in resumed.ask()]


def _assert_plain(x, where="state"):
    """Only dicts, lists, strings, numbers, None and numeric numpy arrays: nothing to unpickle."""
    if isinstance(x, dict):
        for k, v in x.items():
            _assert_plain(k, where)
            _assert_plain(v, f"{where}.{k}")
    elif isinstance(x, (list, tuple)):
        for i, v in enumerate(x):
            _assert_plain(v, f"{where}[{i}]")
    elif isinstance(x, np.ndarray):
        assert x.dtype != object, where
    else:
        assert x is None or isinstance(x, (bool, int, float, str, np.generic)), f"{where}: {type(x).__name__}"


def test_a_qd_optimiser_without_descriptors_is_refused_in_one_line():
    controller, _ = toy_context()
    none = SimpleNamespace(names=(), ranges=())
    with pytest.raises(ConfigError, match="^optimizer=map_elites: .*descriptor=swarm"):
        registry.optimizers.build({"name": "map_elites"}, controller=controller, seed=0, descriptor=none)
    with pytest.raises(ConfigError, match=r"^optimizer.bins: .*\(2: m0, m1\)"):
        build({"name": "map_elites", "bins": [4, 4, 4]})
    with pytest.raises(ConfigError, match="^optimizer.batch_size"):
        build({"name": "cma_me", "batch_size": 21, "emitters": 2})


TINY = ["epochs=3", "world.ticks=60", "fitness.window=30", "descriptor.window=30", "spawns.test=[]", "progress=false",
        "figures=false", "optimizer.batch_size=10", "checkpoint_every=1"]
NO_MLFLOW = ["~reporter.mlflow"]


@pytest.mark.parametrize("preset, extra", [
    ("discover_symbolic", ["optimizer.emitters=2"]),  # with MLflow: the archive is logged
    ("discover_snn", ["world.n_agents=4", *NO_MLFLOW]),
])
def test_discover_presets_end_to_end(tmp_path, preset, extra):
    run = tmp_path / "run"
    r = run_cli([f"experiment={preset}", *TINY, *extra, f"hydra.run.dir={run}"], cwd=tmp_path, timeout=900)
    assert r.returncode == 0, r.stderr
    a = archive_files.load(run)
    assert a.names == ["average_speed", "scatter", "group_rotation"]
    assert len(a.fitness) >= 1 and a.descriptors.shape == (len(a.fitness), 3)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["archive"]["archive_elites"] == len(a.fitness)
    assert summary["best"]["train"] == pytest.approx(a.fitness.max())
    history = [json.loads(x) for x in (run / "history.jsonl").read_text().splitlines()]
    assert [h["archive_elites"] for h in history] == sorted(h["archive_elites"] for h in history)

    # the drawings of the archive
    from swarmlab.tools.archive import write_archive_figures

    paths = write_archive_figures(run, tmp_path / "figs", k=3)
    assert {p.name for p in paths} == {"heatmap.png", "clusters.md", "clusters.csv", "gallery.png", "extremes.png"}
    assert "| cluster |" in (tmp_path / "figs" / "clusters.md").read_text()

    if preset == "discover_symbolic":
        from mlflow.tracking import MlflowClient

        client = MlflowClient(f"sqlite:///{tmp_path / 'outputs' / 'mlflow.db'}")
        exp = client.get_experiment_by_name("swarmlab")
        (tracked,) = client.search_runs(exp.experiment_id, filter_string=f"tags.run_dir = '{run}'")
        logged = {a.path for a in client.list_artifacts(tracked.info.run_id)}
        assert {"archive.npz", "archive.csv"} <= logged


def test_an_interrupted_discovery_resumes_bit_for_bit(tmp_path):
    args = ["experiment=discover_symbolic", *TINY, *NO_MLFLOW, "optimizer.emitters=2", "epochs=4"]
    straight, cut = tmp_path / "straight", tmp_path / "cut"
    assert run_cli([*args, f"hydra.run.dir={straight}"], cwd=tmp_path, timeout=900).returncode == 0
    r = run_cli([*[a for a in args if a != "epochs=4"], "epochs=2", f"hydra.run.dir={cut}"], cwd=tmp_path,
                timeout=900)
    assert r.returncode == 0, r.stderr
    (cut / "summary.json").unlink()  # as if it had been stopped after its epoch-2 checkpoint
    r = run_cli([*args, f"hydra.run.dir={cut}"], cwd=tmp_path, timeout=900)  # the same directory continues
    assert r.returncode == 0, r.stderr
    assert (cut / "archive.csv").read_text() == (straight / "archive.csv").read_text()
    assert np.array_equal(np.load(cut / "archive.npz")["fitness"], np.load(straight / "archive.npz")["fitness"])


def test_a_run_without_an_archive_says_so(tmp_path):
    with pytest.raises(ConfigError, match="no archive"):
        archive_files.load(tmp_path)


def test_the_archive_tool_refuses_a_run_without_an_archive_in_one_line(tmp_path):
    r = run_cli([str(tmp_path)], cwd=tmp_path, module="swarmlab.tools.archive", timeout=300)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "no archive" in lines[0], r.stderr
    r = run_cli([str(tmp_path), "clusters=0"], cwd=tmp_path, module="swarmlab.tools.archive", timeout=300)
    assert r.returncode == 2 and "clusters: expected an integer in [1, " in r.stderr


@pytest.mark.parametrize("name", ["map_elites_eons", "novelty_eons"])
def test_network_archives_resume_bit_exact(name):
    """EONS's mutations as the emitter: a toy behaviour of each network (its size) stands in for
    the episode, so the archive's moves are the optimiser's alone."""
    from swarmlab.core.assembly import build_components, component_configs, compose

    controller = build_components(component_configs(compose(["controller=snn"])))["controller"]
    descriptor = SimpleNamespace(names=TOY_NAMES, ranges=((0.0, 30.0), (0.0, 60.0)))
    cfg = {"name": name, "bins": [10, 10], "batch_size": 12}
    if name == "novelty_eons":
        cfg.update(novelty_threshold=1.0, k_neighbors=3)

    def make():
        return registry.optimizers.build(cfg, controller=controller, seed=5, descriptor=descriptor,
                                         template=controller)

    def run(opt, epochs):
        for _ in range(epochs):
            nets = opt.ask()
            m = np.array([[n.num_neurons, n.num_synapses] for n in nets], dtype=float)
            opt.tell(nets, -np.abs(m[:, 1] - 20.0), m)

    straight = make()
    run(straight, 3)
    state = straight.state()
    _assert_plain(state)
    run(straight, 3)
    resumed = make()
    resumed.restore(state)
    run(resumed, 3)
    a, b = straight.archive_table(), resumed.archive_table()
    assert np.array_equal(a["cells"], b["cells"]) and np.array_equal(a["fitness"], b["fitness"])
    assert a["genomes"] == b["genomes"] and len(a["cells"]) > 1
