"""Report figures and tables from small real runs; run names; per-run figures; held-out scoring."""
import csv
import io
import json

import numpy as np
import pytest
from omegaconf import OmegaConf

from swarmlab.core import assembly
from swarmlab.run import experiment
from swarmlab.tools import report
from swarmlab.run.naming import overrides_hash, run_name

TINY = ["world.ticks=100", "fitness.window=50", "~reporter.mlflow", "progress=false", "figures=false", "eval_seeds=6"]
PIPELINES = {
    "sym": ["experiment=paper_symbolic", "epochs=4", "optimizer.popsize=6"],
    "snn": ["experiment=paper_snn", "epochs=3", "optimizer.population_size=6"],
}


def make_run(root, name, overrides):
    """A real run, in-process, in a directory laid out as Hydra lays it out."""
    cfg = assembly.compose(overrides)
    run_dir = root / name
    (run_dir / ".hydra").mkdir(parents=True)
    OmegaConf.save(cfg, run_dir / ".hydra" / "config.yaml")
    (run_dir / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in overrides))
    experiment.run(cfg, run_dir)
    return run_dir


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("sweep")
    dirs = []
    for key, extra in PIPELINES.items():
        for seed in (0, 1):
            dirs.append(make_run(root, f"{len(dirs)}_{key}_s{seed}", [*extra, *TINY, f"seed={seed}"]))
    return root, dirs


@pytest.fixture(scope="module")
def groups(sweep):
    root, _ = sweep
    runs = [report.read_run(d) for d in report.find_run_dirs([root])]
    return report.pipelines(runs)


def test_runs_are_grouped_by_pipeline(groups):
    assert list(groups) == ["paper_symbolic/symbolic-cmaes", "paper_snn/snn-eons"]
    assert [r.seed for r in groups["paper_snn/snn-eons"]] == [0, 1]
    run = groups["paper_snn/snn-eons"][1]
    assert run.name.startswith("paper_snn/snn-eons/s1/") and run.label == "circliness"
    # held-out scores written by the run itself (eval_seeds=6), spawns after the training spawn 0
    assert run.heldout["seeds"] == [1, 2, 3, 4, 5, 6] and len(run.heldout["scores"]) == 6


def test_best_fitness_figure(groups):
    fig = report.fig_best_fitness(groups)
    top, zoom = fig.axes
    from matplotlib.collections import PolyCollection

    for ax in (top, zoom):
        assert len(ax.lines) == 4  # one line per run
        assert len([c for c in ax.collections if isinstance(c, PolyCollection)]) == 2  # one band per pipeline
    widths = sorted(line.get_linewidth() for line in top.lines)
    assert widths[-2:] == [2.2, 2.2] and widths[0] < 1  # each pipeline's best run highlighted
    assert "circliness" in top.get_ylabel() and "circliness" in zoom.get_ylabel() and zoom.get_xlabel() == "epoch"
    notes = [t.get_text() for t in zoom.texts]
    assert len(notes) == 2 and all("first at epoch" in t for t in notes)
    best_sym = report.best_run(groups["paper_symbolic/symbolic-cmaes"])
    assert any(f"{best_sym.final_best:.4f} first at epoch {best_sym.first_best_epoch}" in t for t in notes)
    lo, hi = zoom.get_ylim()
    assert hi - lo < top.get_ylim()[1] - top.get_ylim()[0]  # zoomed
    # the band bounds the runs' per-epoch best
    band = next(c for c in top.collections if isinstance(c, PolyCollection))
    ys = band.get_paths()[0].vertices[:, 1]
    sym = groups["paper_symbolic/symbolic-cmaes"]
    assert ys.max() == pytest.approx(max(r.column("best").max() for r in sym))


def test_population_figure(groups):
    fig = report.fig_population(groups)
    assert len(fig.axes) == 2
    for ax, (name, runs) in zip(fig.axes, groups.items()):
        best = report.best_run(runs)
        (dots,) = ax.collections
        assert len(dots.get_offsets()) == sum(len(h["fitness"]) for h in best.history)  # every candidate
        assert ax.get_ylabel() == "circliness" and name in ax.get_title()


def test_network_size_figure(groups):
    fig = report.fig_network_size(groups)
    neurons, synapses = fig.axes
    assert len(neurons.lines) == 2 and len(synapses.lines) == 2  # SNN runs only
    assert neurons.get_ylabel() == "neurons" and synapses.get_ylabel() == "synapses"
    fig.canvas.draw()
    for ax in (neurons, synapses):
        ticks = ax.get_yticks()
        assert np.allclose(ticks, np.round(ticks))  # no 7.5 neurons
    assert report.fig_network_size({"sym": groups["paper_symbolic/symbolic-cmaes"]}) is None


def test_heldout_violins(groups):
    fig = report.fig_heldout(groups)
    (ax,) = fig.axes
    from matplotlib.collections import LineCollection, PathCollection, PolyCollection

    bodies = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert len(bodies) == 2  # one violin per pipeline
    (means,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    champions = [report.best_run(runs) for runs in groups.values()]
    mean_x = sorted(seg[0][0] for seg in means.get_segments())
    assert mean_x == pytest.approx(sorted(np.mean(r.heldout["scores"]) for r in champions))
    (dots,) = [c for c in ax.collections if isinstance(c, PathCollection)]
    assert sorted(dots.get_offsets()[:, 0]) == pytest.approx(sorted(r.final_best for r in champions))
    assert ax.get_xlabel() == "circliness" and "6 held-out spawn seeds" in ax.get_title()


def test_comparison_table_values(groups):
    rows = {r["pipeline"]: r for r in report.comparison(groups)}
    for name, runs in groups.items():
        row = rows[name]
        finals = [r.final_best for r in runs]
        assert row["runs"] == 2
        assert row["best_mean"] == pytest.approx(np.mean(finals)) and row["best_std"] == pytest.approx(np.std(finals))
        assert row["best_median"] == pytest.approx(np.median(finals))
        assert row["heldout_mean"] == pytest.approx(np.mean([r.heldout["mean"] for r in runs]))
        assert row["wall_mean"] == pytest.approx(np.mean([r.summary["wall_seconds"] for r in runs]))
        hits = [r.epochs_to(0.95) for r in runs]
        assert row["reached_0.95"] == sum(h is not None for h in hits)
    md = report.markdown(list(rows.values()))
    sym = rows["paper_symbolic/symbolic-cmaes"]
    assert f"| paper_symbolic/symbolic-cmaes | 2 | {sym['best_mean']:.4f} ± {sym['best_std']:.4f} |" in md
    parsed = list(csv.DictReader(io.StringIO(report.to_csv(list(rows.values())))))
    assert [p["pipeline"] for p in parsed] == list(groups)
    assert float(parsed[1]["best_mean"]) == pytest.approx(rows["paper_snn/snn-eons"]["best_mean"])


def test_epochs_to_threshold():
    history = [{"epoch": e, "best": b, "best_so_far": s, "fitness": [b]}
               for e, b, s in [(1, 0.5, 0.5), (2, 0.96, 0.96), (3, 0.9, 0.96), (4, 0.985, 0.985)]]
    run = report.RunData(run_dir=None, name="x/s0", pipeline="x", seed=0, label="circliness", history=history)
    assert run.epochs_to(0.95) == 2 and run.epochs_to(0.98) == 4 and run.epochs_to(0.99) is None
    assert run.first_best_epoch == 4 and run.final_best == 0.985


def test_report_command_writes_figures_and_tables(sweep, tmp_path, capsys):
    root, _ = sweep
    out = tmp_path / "report"
    report.main([str(root), f"out={out}", "mlflow=false"])
    printed = capsys.readouterr().out
    for name in report.FIGURES:
        assert (out / f"{name}.png").stat().st_size > 1000 and (out / f"{name}.svg").is_file()
    table = (out / "comparison.md").read_text()
    assert "paper_snn/snn-eons" in table and "paper_symbolic/symbolic-cmaes" in table
    assert len(list(csv.DictReader((out / "runs.csv").open()))) == 4
    assert "4 runs, 2 pipelines" in printed


def test_report_bad_input_one_line(tmp_path, capsys):
    for argv in ([str(tmp_path / "missing")], [], [str(tmp_path), "parent=abc"], [str(tmp_path), "colour=red"]):
        with pytest.raises(SystemExit) as e:
            report.main(argv)
        err = capsys.readouterr().err.strip().splitlines()
        assert e.value.code == 2 and len(err) == 1 and err[0].startswith("swarmlab-report: error: "), err


def test_per_run_figures(sweep):
    from swarmlab.tools import plots

    _, dirs = sweep
    run = assembly.load_run(dirs[2])  # an SNN run
    made = plots.write_figures(run.run_dir, run.episode, run.genome, 0)
    assert {p.name for p in made} == {"fitness.png", "network_size.png", "episode.png"}
    history = plots.read_history(run.run_dir)
    captured = {}
    real_save = plots._save
    try:
        plots._save = lambda fig, out, **margins: (captured.setdefault("fig", fig), real_save(fig, out, **margins))
        plots.plot_fitness(history, run.run_dir / "figures" / "f.png", label="circliness", title="paper_snn/s0")
    finally:
        plots._save = real_save
    top, zoom = captured["fig"].axes
    assert top.get_ylabel() == "circliness" and "paper_snn/s0" in top.get_title()
    labels = [line.get_label() for line in top.lines]
    # best of epoch drawn above best so far (later = on top)
    assert labels.index("best of epoch") > labels.index("best so far")
    assert zoom.get_ylim()[0] > 0  # the top band, not 0..1


def test_run_names_say_what_a_run_is():
    paper = assembly.compose(["experiment=paper_snn"])
    ablation = assembly.compose(["experiment=ablation_rate3"])
    assert run_name(paper, ["experiment=paper_snn", "seed=0"]) == "paper_snn/snn-eons/s0"
    assert run_name(ablation, ["experiment=ablation_rate3"]) == "ablation_rate3/snn-eons/s0"
    short = run_name(paper, ["experiment=paper_snn", "epochs=100"])
    assert short.startswith("paper_snn/snn-eons/s0/") and short != run_name(paper, ["epochs=200"])
    # where a run executes, what it prints and where it logs leave the name alone
    assert overrides_hash(["evaluator.threads=1", "progress=false", "~reporter.mlflow", "seed=3", "hydra.run.dir=x"]) == ""
    assert overrides_hash(["epochs=100", "world.n_agents=20"]) == overrides_hash(["world.n_agents=20", "epochs=100"])


def test_evaluate_names_never_collide_and_data_folders_stay_clean(sweep, tmp_path, monkeypatch):
    from swarmlab.tools import evaluate

    _, dirs = sweep
    snn = dirs[2]
    a = evaluate.default_output(snn / "best_genome.json", 100, 1, [])
    b = evaluate.default_output(snn / "best_network.json", 100, 1, [])
    c = evaluate.default_output(snn / "best_network.json", 100, 1, ["controller.pre=5"])
    d = evaluate.default_output(snn / "best_network.json", 100, 5, [])
    assert len({a, b, c, d}) == 4 and all(p.parent == snn for p in (a, b, c, d))
    data = tmp_path / "data"
    data.mkdir()
    (data / "net.json").write_text((snn / "best_network.json").read_text())
    monkeypatch.chdir(tmp_path)
    evaluate.main([f"genome={data / 'net.json'}", "seeds=3", "world.ticks=100", "fitness.window=50"])
    assert list(data.iterdir()) == [data / "net.json"]  # nothing written into the data folder
    (out,) = (tmp_path / "outputs" / "evaluations").iterdir()
    assert out.name.startswith("evaluation_net_3_") and len(json.loads(out.read_text())["scores"]) == 3


def test_heldout_in_summary(sweep):
    _, dirs = sweep
    summary = json.loads((dirs[0] / "summary.json").read_text())
    held = json.loads((dirs[0] / "heldout_6.json").read_text())
    assert summary["heldout"]["seeds"] == 6 and summary["heldout"]["first_seed"] == 1
    assert summary["heldout"]["mean"] == pytest.approx(np.mean(held["scores"]))
    run = assembly.load_run(dirs[0])
    again = run.episode.run([run.genome], spawn_seeds=held["seeds"]).scores[0]
    assert np.allclose(again, held["scores"])  # the best controller, on exactly those spawns


def test_eval_seeds_zero_turns_it_off(tmp_path):
    run_dir = make_run(tmp_path, "run", [*PIPELINES["sym"], *TINY[:-1], "epochs=1", "eval_seeds=0"])
    assert "heldout" not in json.loads((run_dir / "summary.json").read_text())
    assert not list(run_dir.glob("heldout_*.json"))
