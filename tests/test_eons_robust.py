"""EONS beyond the paper: restarts, fitness sharing, distinct elites, spawn schedules; and the
paper's run kept exactly as it was."""
import math
import pickle
from types import SimpleNamespace

import numpy as np
import pytest

from swarmlab.core.errors import ConfigError
from swarmlab.components.optimizers.eons import (
    EONS,
    EONSConfig,
    mutate,
    genotype_key,
    new_generator,
    next_population,
    random_network,
    shared_scores,
    structure_key,
)
from swarmlab.snn.network import Network
from swarmlab.run.spawns import epoch_spawns

TEMPLATE = Network.template(2, 4)

# experiment=paper_snn seed=1: best circliness of each of the first 10 epochs, recorded from the
# code before any of the options beyond the paper existed.
PAPER_SNN_SEED1_BEST = [0.08958302886806624, 0.158046682543164, 0.158046682543164, 0.16011569100324463,
                        0.16011569100324463, 0.2053433987213532, 0.2278168916768657, 0.2278168916768657,
                        0.42976951770386373, 0.42976951770386373]


def test_paper_snn_first_epochs_unchanged(tmp_path):
    from swarmlab.core.assembly import compose
    from swarmlab.run.experiment import Experiment

    cfg = compose(["experiment=paper_snn", "seed=1", "epochs=10", "~reporter.mlflow", "figures=false",
                   "progress=false"])
    exp = Experiment(cfg, tmp_path)
    exp.run()
    import json

    best = [json.loads(line)["train/best"] for line in (tmp_path / "history.jsonl").read_text().splitlines()]
    assert best == pytest.approx(PAPER_SNN_SEED1_BEST, rel=0, abs=1e-12)


def flat_fitness(nets):
    """Every network alike: nothing ever improves, so a patient restart must fire."""
    return np.full(len(nets), 0.5)


def test_defaults_leave_the_paper_draws_alone():
    base = EONSConfig(population_size=20, num_best=2)
    off = EONSConfig(population_size=20, num_best=2, restart_patience=0, share_exponent=0.0,
                     distinct_elites=False, restart_keep=3)
    a, b = EONS(base, seed=2, template=TEMPLATE), EONS(off, seed=2, template=TEMPLATE)
    for _ in range(4):
        pa, pb = a.ask(), b.ask()
        assert [genotype_key(n) for n in pa] == [genotype_key(n) for n in pb]
        a.tell(pa, flat_fitness(pa))
        b.tell(pb, flat_fitness(pb))
    assert "restarts" not in a.epoch_stats()


def test_stagnant_population_restarts_and_keeps_the_best():
    cfg = EONSConfig(population_size=20, num_best=2, restart_patience=3, restart_keep=1, restart_min_delta=1e-3)
    opt = EONS(cfg, seed=0, template=TEMPLATE)
    pops = []
    for _ in range(4):
        pop = opt.ask()
        pops.append(pop)
        fit = np.linspace(0.1, 0.9, len(pop))  # the last network is the best, every epoch
        opt.tell(pop, fit)
    # epoch 1 sets the best; epochs 2, 3, 4 do not beat it: the 4th tell restarts
    assert opt.restarts == 1 and opt.epoch_stats()["restarts"] == 1
    fresh = opt.ask()
    assert genotype_key(fresh[0]) == genotype_key(pops[3][-1])  # the kept best network
    previous = {genotype_key(n) for n in pops[3]}
    assert sum(genotype_key(n) in previous for n in fresh[1:]) == 0  # the rest are new random networks
    assert opt.best[1] == pytest.approx(0.9)


@pytest.mark.parametrize("below,restarts", [(0.95, 1), (0.5, 0)])
def test_a_milling_population_is_refined_not_restarted(below, restarts):
    """restart_below: a stagnant population restarts only while its best is under the limit."""
    cfg = EONSConfig(population_size=10, num_best=1, restart_patience=2, restart_min_delta=1e-3,
                     restart_below=below)
    opt = EONS(cfg, seed=0, template=TEMPLATE)
    for _ in range(3):  # the best stays at 0.9: stagnant from the 2nd epoch on
        pop = opt.ask()
        opt.tell(pop, np.linspace(0.1, 0.9, len(pop)))
    assert opt.restarts == restarts


def test_improving_population_never_restarts():
    cfg = EONSConfig(population_size=10, num_best=1, restart_patience=2, restart_min_delta=0.01)
    opt = EONS(cfg, seed=0, template=TEMPLATE)
    for e in range(8):
        pop = opt.ask()
        opt.tell(pop, np.full(len(pop), 0.1 + 0.02 * e))
    assert opt.restarts == 0
    for e in range(2):  # rises of less than min_delta count as stagnation
        pop = opt.ask()
        opt.tell(pop, np.full(len(pop), 0.245 + 0.001 * e))
    assert opt.restarts == 1


@pytest.mark.parametrize("best,restarts", [(0.5, 2), (0.96, 0)])
def test_a_population_that_creeps_restarts_after_restart_every(best, restarts):
    """restart_every: a population still below restart_below that many epochs after its start
    restarts even while it keeps improving (restart_patience never trips)."""
    cfg = EONSConfig(population_size=10, num_best=1, restart_every=3, restart_below=0.95)
    opt = EONS(cfg, seed=0, template=TEMPLATE)
    for e in range(6):
        pop = opt.ask()
        opt.tell(pop, np.full(len(pop), best + 1e-3 * e))  # rising every epoch
    assert opt.restarts == restarts and opt.epoch_stats()["restarts"] == restarts


def test_restart_state_round_trip():
    cfg = EONSConfig(population_size=12, num_best=1, restart_patience=2, restart_min_delta=1e-3, restart_every=3)
    ref = EONS(cfg, seed=4, template=TEMPLATE)
    for _ in range(3):
        pop = ref.ask()
        ref.tell(pop, flat_fitness(pop))
    state = pickle.loads(pickle.dumps(ref.state()))
    other = EONS(cfg, seed=99, template=TEMPLATE)
    other.restore(state)
    for _ in range(4):
        pa, pb = ref.ask(), other.ask()
        assert [genotype_key(n) for n in pa] == [genotype_key(n) for n in pb]
        ref.tell(pa, flat_fitness(pa))
        other.tell(pb, flat_fitness(pb))
    assert ref.restarts == other.restarts >= 1


def test_sharing_divides_by_the_structure_niche():
    rng = new_generator(0)
    a = random_network(TEMPLATE, rng, EONSConfig())
    b = random_network(TEMPLATE, rng, EONSConfig())
    a2 = a.copy()
    a2.edges[next(iter(a2.edges))][0] += 1 if a2.edges[next(iter(a2.edges))][0] < 0 else -1  # same structure
    assert structure_key(a2) == structure_key(a) and genotype_key(a2) != genotype_key(a)
    s = shared_scores([a, a2, b], np.array([0.8, 0.6, 0.4]), 1.0)
    assert s.tolist() == pytest.approx([0.4, 0.3, 0.4])
    assert shared_scores([a, a2, b], np.array([0.8, 0.6, 0.4]), 0.0).tolist() == [0.8, 0.6, 0.4]


def test_distinct_elites_skip_copies():
    rng = new_generator(1)
    cfg = EONSConfig(population_size=6, num_best=3, random_factor=0.0, distinct_elites=True)
    nets = [random_network(TEMPLATE, rng, cfg) for _ in range(3)]
    pop = [nets[0], nets[0].copy(), nets[0].copy(), nets[1], nets[2], nets[2].copy()]
    nxt = next_population(pop, np.array([0.9, 0.9, 0.9, 0.5, 0.7, 0.1]), rng, cfg, TEMPLATE)
    assert [genotype_key(n) for n in nxt[:3]] == [genotype_key(nets[i]) for i in (0, 2, 1)]
    plain = next_population(pop, np.array([0.9, 0.9, 0.9, 0.5, 0.7, 0.1]), rng,
                            EONSConfig(population_size=6, num_best=3, random_factor=0.0), TEMPLATE)
    assert len({genotype_key(n) for n in plain[:3]}) == 1


@pytest.mark.parametrize("kw", [{"restart_patience": -1}, {"restart_keep": 101}, {"share_exponent": -0.5},
                                {"restart_min_delta": math.nan}, {"param_step": -0.1}, {"param_step": math.inf},
                                {"restart_below": math.nan}])
def test_new_options_are_checked(kw):
    with pytest.raises(ConfigError):
        EONSConfig(**kw)


def test_epoch_spawns():
    from swarmlab.run.spawns import SpawnsConfig

    assert epoch_spawns(SpawnsConfig(), 5, 1) == [0]
    three = SpawnsConfig(per_epoch=3)
    a = epoch_spawns(three, 5, 1)
    assert a[0] == 0 and len(set(a)) == 4 and all(1000 <= s < 2000 for s in a[1:])
    assert a == epoch_spawns(SpawnsConfig(per_epoch=3), 5, 1)  # same (seed, epoch), same spawns
    assert a != epoch_spawns(three, 6, 1)
    assert not set(epoch_spawns(SpawnsConfig(per_epoch=50), 7, 2)) & set(range(1, 101))  # test spawns stay out
    with pytest.raises(ConfigError, match="spawns.per_epoch"):
        SpawnsConfig(per_epoch=11, train_pool="1000..1009")


def test_experiment_trains_on_the_epoch_spawns(tmp_path):
    from swarmlab.core.assembly import compose
    from swarmlab.run.experiment import Experiment

    cfg = compose(["seed=3", "epochs=2", "~reporter.mlflow", "figures=false", "progress=false", "optimizer.popsize=4",
                   "world.ticks=20", "fitness.window=10", "spawns.per_epoch=2", "spawns.train=[0,5]",
                   "spawns.test=[]"])  # the end-of-run test scoring would add a third call
    exp = Experiment(cfg, tmp_path)
    seen = []
    evaluate = exp.evaluator.evaluate

    def spy(episode, genomes, spawn_seeds=None, record=False):
        seen.append(list(spawn_seeds))
        return evaluate(episode, genomes, spawn_seeds=spawn_seeds, record=record)

    exp.evaluator.evaluate = spy
    exp.run()
    assert seen == [epoch_spawns(exp.spawns, 0, 3), epoch_spawns(exp.spawns, 1, 3)]
    assert all(s[:2] == [0, 5] and len(s) == 4 for s in seen) and seen[0] != seen[1]


RACE = ["spawns.validation=[500,501]", "spawns.validate_top=3", "spawns.race=true"]


def test_racing_rescores_the_best_on_more_spawns(tmp_path):
    """validate_top=3 and race: the 3 best of the epoch get the mean over the 1 training + 2
    validation spawns, the rest rank below them; the episode count is the honest total."""
    from swarmlab.core import registry
    from swarmlab.core.assembly import build_episode, component_configs, compose, spawns_of
    from swarmlab.run.spawns import score_epoch

    small = ["seed=4", "~reporter.mlflow", "optimizer.popsize=6", "world.ticks=40", "fitness.window=20"]
    cfg = compose([*small, *RACE])
    configs = component_configs(cfg)
    episode = build_episode(configs)
    evaluator = registry.evaluators.build(configs["evaluator"])
    genomes = registry.optimizers.build(configs["optimizer"], controller=episode.controller, seed=4,
                                        template=episode.controller).ask()
    got = score_epoch(evaluator, episode, genomes, spawns_of(cfg), epoch=2, seed=4)
    base = episode.run(genomes, [0]).scores[:, 0]
    more = [500, 501]
    top = np.argsort(-base, kind="stable")[:3]
    assert sorted(got.validated) == sorted(top) and got.episodes == 6 * 1 + 3 * 2 and got.validation_episodes == 6
    assert got.spawns == [0]
    np.testing.assert_array_equal(got.scores[:, 0], base)  # the plain training scores travel along
    full = episode.run([genomes[i] for i in top], [0, *more]).scores
    order = [list(top).index(i) for i in got.validated]
    np.testing.assert_array_equal(got.validation, full[order, 1:].mean(axis=1))
    np.testing.assert_array_equal(got.fitness[top], full.mean(axis=1))
    rest = np.setdiff1d(np.arange(6), top)
    shift = max(0.0, base[rest].max() - full.mean(axis=1).min())  # the unraced rank below every raced candidate
    np.testing.assert_allclose(got.fitness[rest], base[rest] - shift, rtol=0, atol=1e-15)
    assert got.fitness[rest].max() <= got.fitness[top].min()
    assert shift > 0  # this set has an unraced candidate scoring above a raced one's mean
    off = score_epoch(evaluator, episode, genomes, spawns_of(compose(small)), epoch=2, seed=4)
    np.testing.assert_array_equal(off.fitness, base)
    assert off.episodes == 6 and len(off.validated) == 0 and off.validation_episodes == 0
    cut = float(np.sort(base)[-2])  # validate_min: only the two scoring at least this are raced
    two = score_epoch(evaluator, episode, genomes, spawns_of(compose([*small, *RACE, f"spawns.validate_min={cut!r}"])),
                      epoch=2, seed=4)
    assert sorted(two.validated) == sorted(top[:2]) and two.episodes == 6 + 2 * 2
    none = score_epoch(evaluator, episode, genomes, spawns_of(compose([*small, *RACE, "spawns.validate_min=2.0"])),
                       epoch=2, seed=4)
    np.testing.assert_array_equal(none.fitness, base)
    assert none.episodes == 6 and len(none.validated) == 0


def test_validation_spawns_stay_the_same():
    """The validation set is fixed: every epoch scores its candidates on exactly spawns.validation,
    while the training spawns drawn per epoch move."""
    from swarmlab.core.assembly import compose, spawns_of
    from swarmlab.run.spawns import score_epoch

    class Spy:
        def __init__(self):
            self.seen = []

        def evaluate(self, episode, genomes, spawn_seeds=None, record=False):
            self.seen.append(list(spawn_seeds))
            n = len(genomes)
            return SimpleNamespace(fitness=np.arange(n, dtype=float), scores=np.arange(n, dtype=float)[:, None]
                                   * np.ones((1, len(spawn_seeds))))

    for race in (True, False):
        cfg = compose(["seed=1", "~reporter.mlflow", "spawns.validate_top=2", "spawns.validation=[300,301,302]",
                       "spawns.per_epoch=2", f"spawns.race={str(race).lower()}"])
        spy = Spy()
        for epoch in (0, 1, 2):
            score_epoch(spy, None, [0, 1, 2, 3], spawns_of(cfg), epoch, 1)
        trains, validations = spy.seen[0::2], spy.seen[1::2]
        assert validations == [[300, 301, 302]] * 3
        assert len(trains) == 3 and all(t[0] == 0 and len(t) == 3 for t in trains) and trains[0] != trains[1]


def test_param_steps_move_a_property_a_little():
    """param_step=0.02: a weight / delay / threshold mutation moves by a few units within range;
    param_step=0 redraws over the whole range (the paper's)."""
    only_params = dict(add_node_rate=0, delete_node_rate=0, add_edge_rate=0, delete_edge_rate=0)
    for step, small in ((0.02, True), (0.0, False)):
        cfg = EONSConfig(param_step=step, **only_params)
        net, rng = random_network(TEMPLATE, new_generator(5), cfg), new_generator(6)
        moves = []
        for _ in range(400):
            before = ({i: list(v) for i, v in net.nodes.items()}, {k: list(v) for k, v in net.edges.items()})
            mutate(net, rng, cfg)
            for old, new in ((before[0], net.nodes), (before[1], net.edges)):
                for key, vals in new.items():
                    moves += [abs(a - b) for a, b in zip(vals, old[key]) if a != b]
        assert len(moves) > 300
        if small:
            assert max(moves) <= 30 and np.median(moves) <= 6  # sd 0.02 x 254 = 5.1 for weights
        else:
            assert np.median(moves) > 20
        for thr, _, _ in net.nodes.values():
            assert 0 <= thr <= 127
        for w, d in net.edges.values():
            assert -127 <= w <= 127 and 0 <= d <= 255


@pytest.mark.parametrize("extra,budget,epochs,episodes", [
    ([], 25, 6, 24),  # 4 candidates x 1 spawn per epoch; a 7th epoch would make 28
    (["spawns.validate_top=2", "spawns.validation=[500,501,502]", "spawns.race=true"], 35, 3, 30),  # 4 + 2 x 3
    (["spawns.validate_top=2", "spawns.validation=[500,501,502]"], 35, 3, 30),  # validation alone costs the same
])
def test_max_episodes_stops_before_the_budget(tmp_path, extra, budget, epochs, episodes):
    import json

    from swarmlab.core.assembly import compose
    from swarmlab.run.experiment import Experiment

    cfg = compose(["seed=2", "epochs=50", "~reporter.mlflow", "figures=false", "progress=false", "optimizer.popsize=4",
                   "world.ticks=20", "fitness.window=10", "spawns.test=[]", f"max_episodes={budget}", *extra])
    summary = Experiment(cfg, tmp_path).run()
    history = [json.loads(line) for line in (tmp_path / "history.jsonl").read_text().splitlines()]
    assert summary["stop_reason"] == "max_episodes" and summary["epochs"] == len(history) == epochs
    assert summary["episodes"] == sum(h["episodes"] for h in history) <= budget
    assert summary["episodes"] == episodes or extra  # validation may cost less than its bound
    assert summary["validation_episodes"] == sum(h.get("validation_episodes", 0) for h in history)


def test_history_keeps_plain_scores_when_racing(tmp_path):
    """With racing the optimiser ranks by shifted / raced means, but history.jsonl records every
    candidate's plain score on the epoch's training spawns (the first epoch's candidates do not
    depend on racing, so they equal a run without it), plus how many were validated and their best
    validation score."""
    import json

    from swarmlab.core.assembly import compose
    from swarmlab.run.experiment import Experiment

    common = ["seed=4", "epochs=1", "~reporter.mlflow", "figures=false", "progress=false", "optimizer.popsize=6",
              "world.ticks=40", "fitness.window=20", "spawns.test=[]"]
    lines = {}
    for name, extra in [("plain", []), ("raced", RACE)]:
        Experiment(compose([*common, *extra]), tmp_path / name).run()
        lines[name] = json.loads((tmp_path / name / "history.jsonl").read_text().splitlines()[0])
    plain, raced = lines["plain"], lines["raced"]
    assert raced["train/fitness"] == plain["train/fitness"]
    assert raced["train/mean"] == plain["train/mean"] and raced["train/min"] == plain["train/min"]
    assert min(raced["train/fitness"]) >= 0.0
    assert raced["train/best_so_far"] == plain["train/best_so_far"] == max(plain["train/fitness"])
    assert raced["validation/scored"] == 3 and not any(k.startswith("validation") for k in plain)
    assert raced["validation/best"] == raced["validation/best_so_far"] != plain["train/best_so_far"]
    assert raced["episodes"] == 6 + 3 * 2 and raced["validation_episodes"] == 3 * 2
