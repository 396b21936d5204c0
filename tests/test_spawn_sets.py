"""The spawn sets (`spawns.*`): each set's rule, the refusal of sets that share a spawn, the test
set that stays put, the run's best selected on validation, the objective a sweeper reads,
patience, and every score named by its set in history, summary, MLflow and the report."""
import csv
import json
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import ROOT, SMOKE, run_cli
from swarmlab.core.errors import ConfigError
from swarmlab.run.spawns import SpawnsConfig, epoch_spawns, max_epoch_episodes, score_epoch, spawn_set

SMALL = [*SMOKE, "world.ticks=60", "fitness.window=30", "optimizer.popsize=4"]


class Spy:
    """An evaluator whose score of genome g on spawn s is `value(g, s)`; it records every call."""

    def __init__(self, value=lambda g, s: g):
        self.value, self.calls = value, []

    def evaluate(self, episode, genomes, spawn_seeds=None, record=False):
        self.calls.append(([float(g) for g in genomes], list(spawn_seeds)))
        scores = np.array([[self.value(float(g), s) for s in spawn_seeds] for g in genomes], dtype=float)
        return SimpleNamespace(scores=scores, fitness=scores.mean(axis=1))


# -- the sets as written -------------------------------------------------------------------------
def test_a_set_is_a_list_or_a_range():
    assert spawn_set("3..6", "k") == [3, 4, 5, 6] and spawn_set(" 7 .. 7 ", "k") == [7]
    assert spawn_set([5, 2, 9], "k") == [5, 2, 9] and spawn_set(4, "k") == [4]
    assert spawn_set([], "k") == spawn_set("", "k") == spawn_set(None, "k") == []
    for bad in ("6..3", "a..b", "-1..3", "1,2", [1, 1], [-1], [1.5], [True], ["x"]):
        with pytest.raises(ConfigError, match="^spawns.x: "):
            spawn_set(bad, "spawns.x")


def test_the_defaults():
    s = SpawnsConfig()
    assert s.seeds("train") == [0] and s.per_epoch == 0 and s.seeds("train_pool") == list(range(1000, 2000))
    assert s.seeds("validation") == [] and s.validate_top == 1 and s.validate_min == 0.0 and s.race is False
    assert s.seeds("test") == list(range(1, 101))
    assert s.describe() == {"train": "0", "per_epoch": 0, "validation": None, "test": "1..100"}
    assert SpawnsConfig(train=[0, 1000, 1001], validation="200..299", test=[]).describe() == {
        "train": "0,1000,1001", "per_epoch": 0, "validation": "200..299", "test": None}


# -- each set's rule -----------------------------------------------------------------------------
def test_train_spawns_every_epoch():
    """Without per_epoch every epoch trains on exactly spawns.train; the told fitness is the mean."""
    spawns = SpawnsConfig(train=[0, 7, 3], test=[])
    spy = Spy(lambda g, s: g + s / 100)
    for epoch in range(4):
        got = score_epoch(spy, None, [0.1, 0.2], spawns, epoch, seed=5)
        assert got.spawns == [0, 7, 3] and epoch_spawns(spawns, epoch, 5) == [0, 7, 3]
        np.testing.assert_allclose(got.fitness, [0.1 + 0.1 / 3, 0.2 + 0.1 / 3], rtol=1e-12)
        assert got.episodes == 2 * 3 and len(got.validated) == 0 and got.validation_episodes == 0
    assert [c[1] for c in spy.calls] == [[0, 7, 3]] * 4  # one call an epoch: no validation set


def test_per_epoch_draws_from_the_pool_outside_train():
    train = [0, 1000, 1001]
    spawns = SpawnsConfig(train=train, per_epoch=5)
    draws = {}
    for seed in (1, 2):
        for epoch in (0, 1, 2):
            got = epoch_spawns(spawns, epoch, seed)
            assert got[:3] == train and len(got) == 8 and len(set(got)) == 8
            drawn = got[3:]
            assert all(1000 <= s <= 1999 for s in drawn) and not set(drawn) & set(train)  # the pool, not train
            assert epoch_spawns(SpawnsConfig(train=train, per_epoch=5), epoch, seed) == got  # same (seed, epoch)
            draws[seed, epoch] = tuple(drawn)
    assert len(set(draws.values())) == len(draws)  # another epoch or another seed: another draw
    small = SpawnsConfig(train=[0], per_epoch=3, train_pool=[0, 500, 501, 502], test=[])
    assert epoch_spawns(small, 4, 9) == [0, 500, 501, 502]  # the whole pool outside train
    got = score_epoch(Spy(), None, [0.5], small, 4, 9)
    assert got.spawns == [0, 500, 501, 502] and got.episodes == 4


def test_validation_scores_only_the_top_that_reach_validate_min():
    genomes = [0.1, 0.5, 0.3, 0.9, 0.7]
    for top, minimum, expected in ((2, 0.0, [3, 4]), (3, 0.0, [3, 4, 1]), (3, 0.6, [3, 4]), (2, 0.8, [3]),
                                   (1, 0.0, [3]), (2, 0.95, [])):
        spawns = SpawnsConfig(validation=[200, 201], validate_top=top, validate_min=minimum)
        spy = Spy(lambda g, s: g if s == 0 else 1 - g)
        got = score_epoch(spy, None, genomes, spawns, 1, 0)
        assert list(got.validated) == expected
        np.testing.assert_allclose(got.validation, [1 - genomes[i] for i in expected], rtol=1e-12)
        assert got.episodes == 5 + 2 * len(expected) and got.validation_episodes == 2 * len(expected)
        assert spy.calls[0] == (genomes, [0])
        if expected:  # the validated candidates, on exactly the validation set
            assert spy.calls[1] == ([genomes[i] for i in expected], [200, 201]) and len(spy.calls) == 2
        else:
            assert len(spy.calls) == 1
        np.testing.assert_array_equal(got.fitness, genomes)  # without race the told fitness is the training one
        assert max_epoch_episodes(spawns, 5) == 5 + top * 2
    assert max_epoch_episodes(SpawnsConfig(), 5) == 5
    assert max_epoch_episodes(SpawnsConfig(train=[0, 7], per_epoch=3, validation=[200], validate_top=9,
                                           test=[]), 4) == 24


def test_race_changes_the_told_fitness_and_ranks_the_unraced_below():
    genomes = [0.1, 0.5, 0.3, 0.9, 0.7]
    value = lambda g, s: g if s == 0 else 1 - g  # noqa: E731  the validation spawns undo the training order
    plain = score_epoch(Spy(value), None, genomes, SpawnsConfig(validation=[200, 201], validate_top=2), 1, 0)
    raced = score_epoch(Spy(value), None, genomes,
                        SpawnsConfig(validation=[200, 201], validate_top=2, race=True), 1, 0)
    np.testing.assert_array_equal(plain.fitness, genomes)
    np.testing.assert_array_equal(raced.scores, plain.scores)  # the training scores are the same
    np.testing.assert_array_equal(raced.validation, plain.validation)
    np.testing.assert_allclose(raced.fitness[[3, 4]], [(0.9 + 2 * 0.1) / 3, (0.7 + 2 * 0.3) / 3], rtol=1e-12)
    rest = [0, 1, 2]
    assert raced.fitness[rest].max() == pytest.approx(raced.fitness[[3, 4]].min(), abs=1e-15)  # ties the worst raced
    shift = 0.5 - (0.9 + 0.2) / 3
    np.testing.assert_allclose(raced.fitness[rest], np.array([0.1, 0.5, 0.3]) - shift, rtol=0, atol=1e-15)
    assert list(np.argsort(raced.fitness[rest])) == list(np.argsort(np.array(genomes)[rest]))  # order kept
    assert raced.episodes == plain.episodes == 5 + 4
    # no validated candidate reaches validate_min: nothing raced, the told fitness unchanged
    none = score_epoch(Spy(value), None, genomes,
                       SpawnsConfig(validation=[200, 201], validate_top=2, validate_min=5.0, race=True), 1, 0)
    np.testing.assert_array_equal(none.fitness, genomes)
    with pytest.raises(ConfigError, match="spawns.race"):
        SpawnsConfig(race=True)  # nothing to race on


# -- sets that share a spawn ---------------------------------------------------------------------
@pytest.mark.parametrize("kw,pair,spawn", [
    ({"validation": [3, 0]}, "spawns.train and spawns.validation", 0),
    ({"train": [0, 50]}, "spawns.train and spawns.test", 50),
    ({"validation": "90..110"}, "spawns.validation and spawns.test", 90),
    ({"per_epoch": 1, "validation": [1500]}, "spawns.train_pool and spawns.validation", 1500),
    ({"per_epoch": 1, "train_pool": "1..2000"}, "spawns.train_pool and spawns.test", 1),
])
def test_sets_that_overlap_are_refused_naming_both(kw, pair, spawn):
    with pytest.raises(ConfigError) as info:
        SpawnsConfig(**kw)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{pair} overlap (both hold spawn {spawn}")


def test_the_pool_may_hold_validation_spawns_when_nothing_is_drawn():
    assert SpawnsConfig(validation=[1500]).seeds("validation") == [1500]  # per_epoch=0: the pool is unused


@pytest.mark.parametrize("args,needle", [
    (["spawns.validation=[0,5]"], "spawns.train and spawns.validation overlap (both hold spawn 0"),
    (["spawns.train=[0,7]", "spawns.test=1..10"], "spawns.train and spawns.test overlap (both hold spawn 7"),
    (["spawns.validation=50..60"], "spawns.validation and spawns.test overlap (both hold spawn 50"),
])
def test_overlap_refused_in_one_line_before_any_run(tmp_path, args, needle):
    r = run_cli([*args, "epochs=1"], cwd=tmp_path, timeout=300)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert lines[0].startswith("swarmlab: error: ") and needle in lines[0], lines[0]
    assert not (tmp_path / "outputs").exists() and not list(tmp_path.iterdir())  # no run directory


def test_objective_test_is_refused(tmp_path):
    r = run_cli(["objective=test"], cwd=tmp_path, timeout=300)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "objective" in lines[0] and "'test'" in lines[0], r.stderr
    assert not list(tmp_path.iterdir())


# -- runs ------------------------------------------------------------------------------------------
def _run(tmp_path, name, overrides):
    from swarmlab.core.assembly import compose
    from swarmlab.run.experiment import Experiment

    run_dir = tmp_path / name
    run_dir.mkdir()
    summary = Experiment(compose([*SMALL, *overrides]), run_dir).run()
    history = [json.loads(x) for x in (run_dir / "history.jsonl").read_text().splitlines()]
    return run_dir, summary, history


def test_the_test_set_stays_put_when_the_training_spawns_change(tmp_path):
    for name, train in (("default", []), ("moved", ["spawns.train=[0,1000,1001]"]),
                        ("drawn", ["spawns.train=[0,1000,1001]", "spawns.per_epoch=2"])):
        run_dir, summary, _ = _run(tmp_path, name, [*train, "spawns.test=1..100"])
        test = json.loads((run_dir / "test.json").read_text())
        assert test["seeds"] == list(range(1, 101)) and len(test["scores"]) == 100, name
        assert summary["best"]["test"]["seeds"] == 100 and summary["best"]["test"]["first_seed"] == 1, name
        assert summary["best"]["test"]["mean"] == pytest.approx(np.mean(test["scores"])), name
        assert summary["spawns"]["test"] == "1..100"
    assert summary["spawns"]["train"] == "0,1000,1001" and summary["spawns"]["per_epoch"] == 2


@pytest.mark.parametrize("extra,name,on", [
    ([], "train", "train"),  # auto without a validation set
    (["objective=train"], "train", "train"),
    (["objective=validation"], "train", "train"),  # no validation set: the training score
    (["spawns.validation=[200,201]"], "validation", "validation"),  # auto with one
    (["spawns.validation=[200,201]", "objective=validation"], "validation", "validation"),
    (["spawns.validation=[200,201]", "objective=train"], "train", "validation"),
])
def test_objective_in_the_summary(tmp_path, extra, name, on):
    _, summary, _ = _run(tmp_path, "run", extra)
    best = summary["best"]
    assert summary["objective"] == {"name": name, "value": best[name]} and best["selected_on"] == on
    assert (best["validation"] is None) is (on == "train")


def test_without_a_validation_set_the_best_is_the_optimisers(tmp_path):
    _, summary, history = _run(tmp_path, "run", ["epochs=3"])
    best = summary["best"]
    assert best["selected_on"] == "train" and best["validation"] is None
    assert best["train"] == max(h["train/best"] for h in history) == history[-1]["train/best_so_far"]
    assert best["epoch"] == min(h["epoch"] for h in history if h["train/best"] == best["train"])
    assert not any(k.startswith("validation") for h in history for k in h)
    assert summary["validation_episodes"] == 0 and "best_fitness" not in summary


def test_patience_stops_a_run_whose_best_stays(tmp_path):
    """A swarm that never moves: every candidate scores alike, the best of epoch 1 is never beaten
    (on the training or the validation spawns), and patience=2 ends the run at epoch 3. EONS has
    no stop rule of its own for a flat population (CMA-ES would stop on tolfun first)."""
    plugins = tmp_path / "plugins"
    plugins.mkdir()
    for m in ("ext_dynamics", "ext_fitness"):
        shutil.copy(ROOT / "tests" / "data" / "extension_plugins" / f"{m}.py", plugins / f"{m}.py")
    still = [*SMOKE, "controller=snn", "optimizer=eons", "optimizer.population_size=6", "dynamics=still",
             "fitness=mean_radius"]
    for k, (extra, epochs, stop, n) in enumerate(((["patience=2"], 20, "patience", 3),
                                                  (["patience=2", "spawns.validation=[200]"], 20, "patience", 3),
                                                  (["patience=0"], 4, "epochs", 4))):
        run_dir = tmp_path / f"run{k}"
        r = run_cli([*still, *extra, f"epochs={epochs}", f"hydra.run.dir={run_dir}"], cwd=tmp_path,
                    env={"SWARMLAB_PLUGINS": str(plugins)}, timeout=600)
        assert r.returncode == 0, r.stderr[-3000:]
        summary = json.loads((run_dir / "summary.json").read_text())
        history = (run_dir / "history.jsonl").read_text().splitlines()
        assert summary["stop_reason"] == stop, summary
        assert summary["epochs"] == len(history) == n and summary["best"]["epoch"] == 1
        assert summary["best"]["selected_on"] == ("validation" if "spawns.validation=[200]" in extra else "train")


# -- one tracked run with every set: names everywhere ---------------------------------------------
VALIDATION = [200, 201, 202]


@pytest.fixture(scope="module")
def tracked(tmp_path_factory):
    root = tmp_path_factory.mktemp("tracked")
    run_dir, db = root / "run", root / "mlflow.db"
    r = run_cli([*SMOKE, "+reporter=mlflow", f"reporter.mlflow.tracking_uri=sqlite:///{db}", "epochs=3",
                 "optimizer.popsize=6", "spawns.validation=200..202", "spawns.validate_top=2", "spawns.test=1..4",
                 f"hydra.run.dir={run_dir}"], cwd=root, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    history = [json.loads(x) for x in (run_dir / "history.jsonl").read_text().splitlines()]
    return SimpleNamespace(root=root, run_dir=run_dir, db=db, summary=summary, history=history, stdout=r.stdout)


def test_the_best_is_selected_on_validation(tracked):
    from swarmlab.tools import evaluate

    best, history = tracked.summary["best"], tracked.history
    assert best["selected_on"] == "validation"
    genome = tracked.run_dir / "best_genome.json"
    again = evaluate.evaluate(genome, "validation", [])
    assert again["set"] == "validation" and again["seeds"] == VALIDATION
    assert best["validation"] == pytest.approx(again["mean"], rel=1e-12)  # best_genome.json is the selected one
    train = evaluate.evaluate(genome, "train", [])
    assert train["seeds"] == [0] and best["train"] == pytest.approx(train["mean"], rel=1e-12)
    # the highest validation score of the run, first found in the epoch it names
    assert best["validation"] == max(h["validation/best"] for h in history) == history[-1]["validation/best_so_far"]
    assert best["epoch"] == min(h["epoch"] for h in history if h["validation/best"] == best["validation"])
    assert tracked.summary["objective"] == {"name": "validation", "value": best["validation"]}
    assert "selected on validation" in tracked.stdout


def test_every_score_is_named_by_its_set_in_history_and_summary(tracked):
    for h in tracked.history:
        assert {"train/best", "train/mean", "train/min", "train/max", "train/best_so_far", "train/fitness",
                "validation/scored", "validation/best", "validation/best_so_far", "validation_episodes"} <= set(h)
        assert not {"best", "mean", "min", "max", "best_so_far", "fitness", "raced", "raced_best"} & set(h)
        assert h["validation/scored"] == 2 and h["validation_episodes"] == 2 * 3 and h["episodes"] == 6 + 2 * 3
        assert len(h["train/fitness"]) == 6 and h["train/best"] == max(h["train/fitness"])
    s = tracked.summary
    assert set(s["best"]) == {"selected_on", "epoch", "train", "validation", "test"}
    test = json.loads((tracked.run_dir / "test.json").read_text())
    assert test["seeds"] == [1, 2, 3, 4]
    assert s["best"]["test"]["mean"] == pytest.approx(np.mean(test["scores"])) and s["best"]["test"]["seeds"] == 4
    assert s["spawns"] == {"train": "0", "per_epoch": 0, "validation": "200..202", "test": "1..4"}
    assert s["validation_episodes"] == 3 * 2 * 3 and s["episodes"] == 3 * (6 + 2 * 3)
    assert not {"best_fitness", "heldout", "spawn_seeds"} & set(s)


def test_every_score_is_named_by_its_set_in_mlflow(tracked):
    from mlflow.tracking import MlflowClient

    c = MlflowClient(f"sqlite:///{tracked.db}")
    (run,) = c.search_runs([c.get_experiment_by_name("swarmlab").experiment_id])
    m, tags, best = run.data.metrics, run.data.tags, tracked.summary["best"]
    for key in ("train/best", "train/mean", "train/best_so_far", "validation/best", "validation/best_so_far"):
        assert [p.step for p in c.get_metric_history(run.info.run_id, key)] == [1, 2, 3], key
    assert m["train/best"] == tracked.history[-1]["train/best"]
    assert m["validation/best"] == pytest.approx(tracked.history[-1]["validation/best"])
    assert m["test/mean"] == pytest.approx(best["test"]["mean"])
    assert {"test/std", "test/median", "test/min", "test/max"} <= set(m)
    assert m["best/train"] == pytest.approx(best["train"]) and m["best/validation"] == pytest.approx(best["validation"])
    assert m["objective"] == pytest.approx(best["validation"])
    assert tags["objective"] == "validation" and tags["best.selected_on"] == "validation"
    assert not {"best", "best_so_far", "raced", "raced_best", "heldout_mean"} & set(m)
    assert "test.json" in {a.path for a in c.list_artifacts(run.info.run_id)}


def test_every_score_is_named_by_its_set_in_the_report(tracked, tmp_path, capsys):
    from swarmlab.tools import report

    out = tmp_path / "report"
    report.main([str(tracked.run_dir), f"out={out}", "mlflow=false"])
    capsys.readouterr()
    (row,) = list(csv.DictReader((out / "comparison.csv").open()))
    best = tracked.summary["best"]
    assert float(row["train_mean"]) == pytest.approx(best["train"])
    assert float(row["validation_mean"]) == pytest.approx(best["validation"]) and row["validation_runs"] == "1"
    assert float(row["test_mean"]) == pytest.approx(best["test"]["mean"]) and row["test_runs"] == "1"
    assert not any(k.startswith(("best_", "heldout")) for k in row)
    (run,) = list(csv.DictReader((out / "runs.csv").open()))
    assert float(run["train"]) == pytest.approx(best["train"]) and float(run["validation"]) == pytest.approx(
        best["validation"])
    assert float(run["test_mean"]) == pytest.approx(best["test"]["mean"]) and run["test_spawns"] == "4"
    assert (out / "test.png").is_file() and not (out / "heldout.png").exists()


def test_evaluate_names_the_set(tracked, tmp_path, monkeypatch):
    from swarmlab.tools import evaluate

    monkeypatch.chdir(tmp_path)
    genome = tracked.run_dir / "best_genome.json"
    for spawns, name, seeds in (("test", "test", [1, 2, 3, 4]), ("validation", "validation", VALIDATION),
                                ("train", "train", [0]), ("5..6", "custom", [5, 6]), ("[9,3]", "custom", [9, 3])):
        evaluate.main([f"genome={genome}", f"spawns={spawns}"])
        first, last = seeds[0], seeds[-1]
        matches = list(tracked.run_dir.glob(f"evaluation_best_genome_{name}_{first}-{last}*.json"))
        assert len(matches) == 1, (spawns, matches)
        ev = json.loads(matches[0].read_text())
        assert ev["set"] == name and ev["seeds"] == seeds
    test = json.loads((tracked.run_dir / "evaluation_best_genome_test_1-4.json").read_text())
    assert test["mean"] == pytest.approx(tracked.summary["best"]["test"]["mean"])  # the run's own test score
    from mlflow.tracking import MlflowClient

    c = MlflowClient(f"sqlite:///{tracked.db}")
    (run,) = c.search_runs([c.get_experiment_by_name("swarmlab").experiment_id])
    metrics = c.get_run(run.info.run_id).data.metrics
    assert metrics["eval/validation/best_genome/mean"] == pytest.approx(tracked.summary["best"]["validation"])
    assert metrics["eval/test/best_genome/mean"] == pytest.approx(test["mean"])


def test_animate_load_gives_the_runs_spawn_sets(tracked):
    from swarmlab.tools import animate

    episode, genome, spawns = animate.load(tracked.run_dir / "best_genome.json", [])
    assert spawns.seeds("train") == [0] and spawns.seeds("validation") == VALIDATION
    assert spawns.seeds("test") == [1, 2, 3, 4] and episode.world.ticks == 60


def test_a_pipelines_best_run_is_chosen_on_the_selection_score():
    from swarmlab.tools import report

    def run(name, train, validation):
        best = {"train": train, "validation": validation, "selected_on": "validation" if validation else "train"}
        return report.RunData(run_dir=Path(name), name=name, pipeline="p", seed=0, label="circliness",
                              history=[{"epoch": 1, "train/best": train, "train/best_so_far": train,
                                        "train/fitness": [train]}], summary={"best": best})

    a, b = run("a", 0.9, 0.5), run("b", 0.6, 0.7)
    assert report.best_run([a, b]) is b  # validation, never the higher training score
    assert report.best_run([run("c", 0.9, None), run("d", 0.6, None)]).name == "c"  # no validation: train
