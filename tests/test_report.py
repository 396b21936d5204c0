"""Report figures and tables from small real runs; run names; per-run figures; test scoring."""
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

TINY = ["world.ticks=100", "fitness.window=50", "~reporter.mlflow", "progress=false", "figures=false", "spawns.test=1..6"]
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
    # test scores written by the run itself (spawns.test=1..6)
    assert run.test["seeds"] == [1, 2, 3, 4, 5, 6] and len(run.test["scores"]) == 6
    assert run.test_spawns == [1, 2, 3, 4, 5, 6] and run.validation is None and run.selection == run.final_best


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
    assert ys.max() == pytest.approx(max(r.column("train/best").max() for r in sym))


def test_population_figure(groups):
    fig = report.fig_population(groups)
    assert len(fig.axes) == 2
    for ax, (name, runs) in zip(fig.axes, groups.items()):
        best = report.best_run(runs)
        (dots,) = ax.collections
        assert len(dots.get_offsets()) == sum(len(h["train/fitness"]) for h in best.history)  # every candidate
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


def test_test_violins(groups):
    fig = report.fig_test(groups)
    (ax,) = fig.axes
    from matplotlib.collections import LineCollection, PathCollection, PolyCollection

    bodies = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert len(bodies) == 2  # one violin per pipeline
    (means,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    champions = [report.best_run(runs) for runs in groups.values()]
    mean_x = sorted(seg[0][0] for seg in means.get_segments())
    assert mean_x == pytest.approx(sorted(np.mean(r.test["scores"]) for r in champions))
    (dots,) = [c for c in ax.collections if isinstance(c, PathCollection)]
    assert sorted(dots.get_offsets()[:, 0]) == pytest.approx(sorted(r.final_best for r in champions))
    assert ax.get_xlabel() == "circliness" and "6 test spawns" in ax.get_title()


def test_comparison_table_values(groups):
    rows = {r["pipeline"]: r for r in report.comparison(groups)}
    for name, runs in groups.items():
        row = rows[name]
        finals = [r.final_best for r in runs]
        assert row["runs"] == 2
        assert row["train_mean"] == pytest.approx(np.mean(finals)) and row["train_std"] == pytest.approx(np.std(finals))
        assert row["train_median"] == pytest.approx(np.median(finals))
        assert row["test_runs"] == 2
        assert row["test_mean"] == pytest.approx(np.mean([r.test["mean"] for r in runs]))
        assert row["test_std"] == pytest.approx(np.std([r.test["mean"] for r in runs]))
        assert row["validation_runs"] == 0  # no validation set
        assert row["wall_mean"] == pytest.approx(np.mean([r.summary["wall_seconds"] for r in runs]))
        hits = [r.epochs_to(0.95) for r in runs]
        assert row["reached_0.95"] == sum(h is not None for h in hits)
    md = report.markdown(list(rows.values()))
    sym = rows["paper_symbolic/symbolic-cmaes"]
    assert f"| paper_symbolic/symbolic-cmaes | 2 | {sym['train_mean']:.4f} ± {sym['train_std']:.4f} |" in md
    parsed = list(csv.DictReader(io.StringIO(report.to_csv(list(rows.values())))))
    assert [p["pipeline"] for p in parsed] == list(groups)
    assert float(parsed[1]["train_mean"]) == pytest.approx(rows["paper_snn/snn-eons"]["train_mean"])
    assert float(parsed[1]["test_mean"]) == pytest.approx(rows["paper_snn/snn-eons"]["test_mean"])


def test_epochs_to_threshold():
    history = [{"epoch": e, "train/best": b, "train/best_so_far": s, "train/fitness": [b]}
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
        if name == "trials":  # a sampled sweep's figure only
            assert not (out / f"{name}.png").exists() and not (out / "trials.csv").exists()
            continue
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
    test = list(range(1, 101))
    a = evaluate.default_output(snn / "best_genome.json", "test", test, [])
    b = evaluate.default_output(snn / "best_network.json", "test", test, [])
    c = evaluate.default_output(snn / "best_network.json", "test", test, ["controller.pre=5"])
    d = evaluate.default_output(snn / "best_network.json", "custom", list(range(5, 105)), [])
    e = evaluate.default_output(snn / "best_network.json", "custom", test, [])
    f = evaluate.default_output(snn / "best_network.json", "custom", [1, 3, 100], [])  # same ends, other spawns
    g = evaluate.default_output(snn / "best_network.json", "custom", [1, 2, 100], [])
    assert len({a, b, c, d, e, f, g}) == 7 and all(p.parent == snn for p in (a, b, c, d, e, f, g))
    assert a.name == "evaluation_best_genome_test_1-100.json"
    data = tmp_path / "data"
    data.mkdir()
    (data / "net.json").write_text((snn / "best_network.json").read_text())
    monkeypatch.chdir(tmp_path)
    evaluate.main([f"genome={data / 'net.json'}", "spawns=1..3", "world.ticks=100", "fitness.window=50"])
    assert list(data.iterdir()) == [data / "net.json"]  # nothing written into the data folder
    (out,) = (tmp_path / "outputs" / "evaluations").iterdir()
    assert out.name.startswith("evaluation_net_custom_1-3_") and len(json.loads(out.read_text())["scores"]) == 3


def test_test_scores_in_summary(sweep):
    _, dirs = sweep
    summary = json.loads((dirs[0] / "summary.json").read_text())
    held = json.loads((dirs[0] / "test.json").read_text())
    test = summary["best"]["test"]
    assert test["seeds"] == 6 and test["first_seed"] == 1 and held["seeds"] == [1, 2, 3, 4, 5, 6]
    assert test["mean"] == pytest.approx(np.mean(held["scores"]))
    assert summary["spawns"]["test"] == "1..6" and "heldout" not in summary and "best_fitness" not in summary
    run = assembly.load_run(dirs[0])
    again = run.episode.run([run.genome], spawn_seeds=held["seeds"]).scores[0]
    assert np.allclose(again, held["scores"])  # the best controller, on exactly those spawns


def test_an_empty_test_set_turns_it_off(tmp_path):
    run_dir = make_run(tmp_path, "run", [*PIPELINES["sym"], *TINY[:-1], "epochs=1", "spawns.test=[]"])
    summary = json.loads((run_dir / "summary.json").read_text())
    assert "test" not in summary["best"] and summary["spawns"]["test"] is None
    assert not (run_dir / "test.json").exists()
