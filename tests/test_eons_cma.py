"""optimizer=eons_cma: EONS, then CMA-ES on the parameters of the structure EONS found."""
import json

import numpy as np
import pytest

from swarmlab.core.errors import ConfigError

# a short SNN run: tiny population and episodes; refine_from=-1 switches to CMA-ES after epoch 1
SMALL = ["experiment=paper_snn", "optimizer=eons_cma", "optimizer.population_size=8", "world.ticks=60",
         "fitness.window=30", "~reporter.mlflow", "figures=false", "progress=false", "spawns.test=[]",
         "optimizer.refine_from=-1", "optimizer.refine_popsize=5", "optimizer.refine_spawns=2"]


def history(run_dir):
    return [json.loads(x) for x in (run_dir / "history.jsonl").read_text().splitlines()]


def test_layout_reads_and_writes_the_live_parameters():
    from swarmlab.components.optimizers.eons import EONSConfig, genotype_key, new_generator, random_network
    from swarmlab.components.optimizers.eons_cma import _Layout
    from swarmlab.snn.network import Network

    rng = new_generator(5)
    net = random_network(Network.template(2, 4), rng, EONSConfig(starting_edges=40))
    lay = _Layout(net, ["Threshold", "Leak", "Weight", "Delay"])
    nodes, edges = net.live_graph()
    assert len(lay.slots) == 2 * len(nodes) + 2 * len(edges)  # the axon delay's range is 0..0: not searched
    x = lay.values(net)
    assert genotype_key(lay.network(net, x)) == genotype_key(net)  # its own values give the same network
    far = lay.network(net, x + 1e6)  # clipped to each range, rounded to integers
    assert all(v[0] == 127 for k, v in far.nodes.items() if k in nodes)
    assert all(v[0] == 127 and v[1] == 255 for k, v in far.edges.items() if k in set(edges))
    dead = set(net.edges) - set(edges)
    assert all(far.edges[k] == net.edges[k] for k in dead)  # dead parts are left as they were
    only = _Layout(net, ["Weight"])
    assert len(only.slots) == len(edges)
    half = only.network(net, only.values(net) + 0.4)
    assert genotype_key(half) == genotype_key(net)


def test_refining_epochs_score_on_more_spawns(tmp_path):
    from swarmlab.core.assembly import compose
    from swarmlab.run.experiment import Experiment
    from swarmlab.run.spawns import epoch_spawns

    cfg = compose([*SMALL, "seed=3", "epochs=3"])
    exp = Experiment(cfg, tmp_path)
    seen = []
    evaluate = exp.evaluator.evaluate

    def spy(episode, genomes, spawn_seeds=None, record=False):
        seen.append((len(genomes), list(spawn_seeds)))
        return evaluate(episode, genomes, spawn_seeds=spawn_seeds, record=record)

    exp.evaluator.evaluate = spy
    summary = exp.run()
    h = history(tmp_path)
    assert [r["refining"] for r in h] == [0, 1, 1]
    assert seen[0][1] == [0]  # exploring: the run's training spawns
    for epoch in (1, 2):  # refining: 2 more from the pool, drawn per epoch; 5 candidates + the mean
        spawns = epoch_spawns(exp.spawns, epoch, 3, extra=2)
        assert spawns[0] == 0 and len(spawns) == 3 and all(1000 <= s < 2000 for s in spawns[1:])
        assert h[epoch]["episodes"] == 6 * 3
    assert [r["episodes"] for r in h][0] == 8
    assert summary["episodes"] == 8 + 2 * 18
    assert len({tuple(s) for _, s in seen[1:]}) == 2  # fresh spawns each refining epoch
    # every refined candidate has the structure EONS's best had
    best = exp.optimizer.base
    from swarmlab.components.optimizers.eons import structure_key

    assert all(structure_key(g) == structure_key(best) for g in exp.optimizer.ask())


def test_budget_counts_the_extra_spawns(tmp_path):
    from swarmlab.core.assembly import compose
    from swarmlab.run.experiment import Experiment

    summary = Experiment(compose([*SMALL, "seed=3", "epochs=50", "max_episodes=40"]), tmp_path).run()
    assert summary["stop_reason"] == "max_episodes"
    assert summary["episodes"] == 8 + 18 <= 40  # a third epoch would cost 18 more


def test_resume_is_exact(tmp_path):
    """Stopped after 3 epochs (one exploring, two refining) and continued to 6 (two exploring
    again, one refining): the same history
    and result as a run of 6 straight through (pycma's state and numpy's global generator)."""
    from swarmlab.core.assembly import compose
    from swarmlab.run import experiment

    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    for d in (straight, resumed):
        d.mkdir()
    common = [*SMALL, "seed=7", "checkpoint_every=1", "optimizer.refine_epochs=2"]  # explore, refine x2, explore x2, ...
    experiment.run(compose([*common, "epochs=6"]), straight)
    experiment.run(compose([*common, "epochs=3"]), resumed)
    (resumed / "summary.json").unlink()  # finished at 3: continue it as an interrupted run
    experiment.run(compose([*common, "epochs=6", f"resume={resumed}"]), resumed)
    volatile = {"sim_seconds", "opt_seconds", "epoch_seconds", "wall_seconds"}

    def strip(rows):
        return [{k: v for k, v in r.items() if k not in volatile} for r in rows]

    assert strip(history(resumed)) == strip(history(straight))
    assert (resumed / "best_genome.json").read_text() == (straight / "best_genome.json").read_text()


def test_pool_overlap_is_refused_before_compute(tmp_path):
    from swarmlab.core.assembly import compose
    from swarmlab.run.experiment import Experiment

    with pytest.raises(ConfigError, match=r"spawns.train_pool and spawns.validation overlap .*eons_cma"):
        Experiment(compose([*SMALL, "spawns.validation=1500..1501"]), tmp_path)
    # the same sets with plain EONS (no extra spawns) are fine
    Experiment(compose([*[s for s in SMALL if "refine" not in s and "eons_cma" not in s],
                        "spawns.validation=1500..1501"]), tmp_path / "plain")


@pytest.mark.parametrize("kw,field", [
    ({"refine_sigma": 0.0}, "optimizer.refine_sigma"),
    ({"refine_popsize": 1}, "optimizer.refine_popsize"),
    ({"refine_spawns": -1}, "optimizer.refine_spawns"),
    ({"refine_props": ["Weight", "Colour"]}, "optimizer.refine_props"),
    ({"refine_props": []}, "optimizer.refine_props"),
    ({"refine_from": float("nan")}, "optimizer.refine_from"),
])
def test_refine_options_are_checked(kw, field):
    from swarmlab.components.optimizers.eons_cma import EONSCMAConfig

    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        EONSCMAConfig(**kw)


def test_cli_refuses_a_bad_refine_option(tmp_path):
    from conftest import run_cli

    r = run_cli(["experiment=snn_refine", "optimizer.refine_props=[Colour]", f"hydra.run.dir={tmp_path / 'x'}"],
                cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "optimizer.refine_props" in lines[0]
    assert not (tmp_path / "x").exists()


def test_the_mean_is_scored_as_the_last_candidate():
    from swarmlab.components.optimizers.eons_cma import EONSCMA, EONSCMAConfig
    from swarmlab.components.optimizers.eons import genotype_key

    opt = EONSCMA(EONSCMAConfig(population_size=6, refine_from=-1, refine_popsize=4, starting_edges=30), seed=2)
    nets = opt.ask()
    opt.tell(nets, np.linspace(0, 1, len(nets)))
    assert opt.phase == "refine" and opt.extra_spawns == opt.cfg.refine_spawns
    cands = opt.ask()
    assert len(cands) == 5
    assert genotype_key(cands[-1]) == genotype_key(opt.layout.network(opt.base, opt.es.mean))
    opt.tell(cands, np.array([0.1, 0.2, 0.3, 0.4, 0.9]))
    assert opt.best[1] == 0.9 and genotype_key(opt.best[0]) == genotype_key(cands[-1])
    with pytest.raises(ValueError, match="eons_cma.tell"):
        opt.ask()
        opt.tell(cands[:3], np.zeros(3))


def test_refining_and_exploring_alternate():
    from swarmlab.components.optimizers.eons import genotype_key
    from swarmlab.components.optimizers.eons_cma import EONSCMA, EONSCMAConfig

    opt = EONSCMA(EONSCMAConfig(population_size=6, refine_from=0.5, refine_popsize=4, refine_epochs=2,
                                starting_edges=30), seed=4)
    high = lambda n: np.linspace(0.6, 0.9, n)  # noqa: E731
    opt.tell(opt.ask(), high(6))
    assert (opt.phase, opt.refinements) == ("refine", 1)
    for _ in range(2):
        cands = opt.ask()
        opt.tell(cands, high(len(cands)))
    assert opt.phase == "explore" and opt.extra_spawns == 0
    assert genotype_key(opt.eons.population[-1]) == genotype_key(cands[-1])  # the refined centre joins EONS
    opt.tell(opt.ask(), high(6))
    assert opt.phase == "explore"  # at least refine_epochs of exploring first
    opt.tell(opt.ask(), high(6))
    assert (opt.phase, opt.refinements) == ("refine", 2)
    low = EONSCMA(EONSCMAConfig(population_size=6, refine_from=0.95, starting_edges=30), seed=4)
    low.tell(low.ask(), high(6))
    assert low.phase == "explore" and low.best[1] == 0.9  # below refine_from: EONS's best
