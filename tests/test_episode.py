"""The compiled batch episode: order within a tick, determinism, evaluators agree."""
import numba
import numpy as np
import pytest

from helpers import episode_for
from swarmlab.core import registry
from swarmlab.components.evaluators import JoblibConfig, JoblibEvaluator


def test_controller_acts_on_previous_tick_reading():
    # two agents face each other 1 m apart; "seen" -> stop, "not seen" -> drive.
    ep, _ = episode_for(["world.n_agents=2"])
    ep.world.spawn = lambda seeds: (np.array([[[0.0, 0.0], [1.0, 0.0]]]), np.array([[0.0, np.pi]]))
    genome = np.array([[0.5, 0.5, 1.0, 0.5]])  # v_a = 0, w_a = 0, v_b = v_max, w_b = 0
    res = ep.run(genome, spawn_seeds=[0], record=True)
    traj = res.trajectory[0, 0]
    dt, v = 1 / 7.5, 0.2
    # tick 0 acts on the initial reading 0: both drive; then both sense each other
    assert traj[0, 0, 0] == pytest.approx(v * dt)
    assert traj[0, 0, 3] == 1 and traj[0, 1, 3] == 1
    # tick 1 acts on tick 0's reading: both stop
    assert traj[1, 0, 0] == pytest.approx(v * dt)
    assert traj[5, 1, 0] == pytest.approx(1.0 - v * dt)


def test_batch_matches_single_runs_and_thread_count():
    ep, _ = episode_for(["world.ticks=200", "fitness.window=100"])
    genomes = np.random.default_rng(1).uniform(size=(12, 4))
    numba.set_num_threads(1)
    one = ep.run(genomes, [0, 5])
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    many = ep.run(genomes, [0, 5])
    assert np.array_equal(one.series, many.series)
    single = ep.run(genomes[7:8], [0, 5])
    assert np.array_equal(single.series[0], many.series[7])
    assert one.scores.shape == (12, 2) and np.all((one.scores >= 0) & (one.scores <= 1))
    default = ep.run(genomes[7:8])  # no spawns named: spawn 0, the paper's training spawn
    assert default.scores.shape == (1, 1) and np.array_equal(default.scores[0], many.scores[7, :1])


@pytest.mark.parametrize("backend", ["loky", "threading"])  # threading: two chunks' kernels at once in one process
def test_joblib_evaluator_bit_identical_to_local(backend):
    ep, _ = episode_for(["world.ticks=150", "fitness.window=50"])
    genomes = list(np.random.default_rng(2).uniform(size=(6, 4)))
    local = registry.evaluators.build({"name": "local"}).evaluate(ep, genomes)
    threads = 2 if backend == "threading" else 1  # loky caps a worker's NUMBA_NUM_THREADS at cores // n_jobs
    pool = JoblibEvaluator(JoblibConfig(n_jobs=2, threads_per_job=threads, backend=backend)).evaluate(ep, genomes)
    assert np.array_equal(local.scores, pool.scores)


def test_known_miller_mills_and_spinner_does_not():
    ep, _ = episode_for()
    res = ep.run(np.array([[0.8, 0.5, 0.8, 0.4], [0.5, 1.0, 0.5, 1.0]]))
    assert res.fitness[0] > 0.97  # a milling binary controller
    assert res.fitness[1] < 0.6  # spinning in place does not mill


def test_rounding_is_switchable():
    ep, _ = episode_for()
    c = ep.controller
    assert np.allclose(c.actions([[0.51, 0.5, 0.0, 1.0]]), [[0.0, 0.0, -0.2, 2.0]])
    ep2, _ = episode_for(["controller.rounding=0"])
    assert ep2.controller.actions([[0.51, 0.5, 0.0, 1.0]])[0, 0] == pytest.approx(0.2 * 0.02)
    grid = np.unique(c.actions(np.linspace(0, 1, 1001)[:, None].repeat(4, axis=1))[:, 0])
    assert len(grid) == 21


def test_episode_groups():
    from swarmlab.core.episode import episode_groups

    assert episode_groups(np.array([0, 0, 0, 0, 0, 1, 1, 2]), 2).tolist() == [0, 2, 4, 5, 7, 8]
    assert episode_groups(np.array([3, 3, 3]), 8).tolist() == [0, 3]
    assert episode_groups(np.array([0, 1, 0]), 8).tolist() == [0, 1, 2, 3]  # only consecutive jobs
    assert episode_groups(np.zeros(0, np.int64), 4).tolist() == [0]


@pytest.mark.parametrize("overrides", [["sensor.p_false_negative=0.1", "sensor.p_false_positive=0.05"],
                                       ["world.n_agents=64", "world.arena_size=3.0", "world.ticks=60",
                                        "fitness.window=30"]])
def test_episodes_side_by_side_equal_one_per_task(overrides):
    """The SNN runs up to lanes // n episodes of one network in one task (one act for all their
    agents); every series, score and recorded trajectory equals one episode per task, also with
    sensor noise (keyed by each episode's spawn), on the grid paths with sensor memory (n = 64)
    and in uneven groups."""
    from swarmlab.components.controllers.snn import SNNController
    from swarmlab.snn.network import Network

    ep, _ = episode_for(["controller=snn", "world.ticks=150", "fitness.window=100", *overrides])
    assert ep.episodes_together == SNNController.lanes // ep.world.n_agents  # 16 of 10 robots, 2 of 64
    from swarmlab.core.paths import shipped_networks

    nets = [Network.load(shipped_networks()[name]) for name in ("authors_mill_7node", "authors_mill_52node")]
    seeds = [0, 4, 9, 2, 7, 12, 3, 15, 1, 8, 21, 5, 6, 30, 11, 14, 19]  # a full group (the lane count's own loop) and one more
    alone_eps = ep.episodes_together
    ep.episodes_together = 1
    alone = ep.run(nets, spawn_seeds=seeds, record=True)
    plain = ep.run(nets, spawn_seeds=seeds)
    for together in sorted({alone_eps, 2, 3}):
        ep.episodes_together = together
        grouped = ep.run(nets, spawn_seeds=seeds, record=True)
        np.testing.assert_array_equal(grouped.trajectory, alone.trajectory)
        np.testing.assert_array_equal(grouped.series, alone.series)
        unrecorded = ep.run(nets, spawn_seeds=seeds)
        np.testing.assert_array_equal(unrecorded.series, plain.series)
        np.testing.assert_array_equal(unrecorded.scores, alone.scores)
    assert alone.trajectory[..., 3].any()  # the sensors see something: the controllers react


def test_fitness_features_only_where_the_fitness_reads_them():
    ep, _ = episode_for(["world.ticks=200", "fitness.window=60"])
    assert ep.first_tick == 140
    genomes = np.random.default_rng(2).uniform(size=(5, 4))
    fast, recorded = ep.run(genomes, [0, 5]), ep.run(genomes, [0, 5], record=True)
    assert fast.scores.shape == (5, 2)
    np.testing.assert_array_equal(fast.scores, recorded.scores)  # the same scores, bit for bit
    np.testing.assert_array_equal(fast.series[:, :, 140:], recorded.series[:, :, 140:])
    assert not fast.series[:, :, :140].any() and recorded.series[:, :, :140].all()  # recorded: every tick


def test_fitness_without_first_tick_reads_every_tick_and_a_bad_one_is_refused():
    from swarmlab.core.episode import Episode
    from swarmlab.core.errors import ConfigError

    ep, _ = episode_for(["world.ticks=50", "fitness.window=20"])

    class Plain:  # a duck-typed fitness plugin with no first_tick
        kernel_module, n_features = ep.fitness.kernel_module, ep.fitness.n_features
        kernel_params, reduce = ep.fitness.kernel_params, ep.fitness.reduce

    plain = Episode(ep.world, ep.dynamics, ep.sensor, ep.controller, Plain())
    assert plain.first_tick == 0 and plain.run(np.array([[0.8, 0.5, 0.85, 0.4]])).series.all()
    for bad in (-1, 51, 2.5, True):
        Plain.first_tick = lambda self, ticks, bad=bad: bad
        with pytest.raises(ConfigError, match="first_tick"):
            Episode(ep.world, ep.dynamics, ep.sensor, ep.controller, Plain())


def test_small_swarms_compile_the_every_pair_parts_with_the_same_results():
    """Below GRID_MIN_AGENTS the plane world and the binary cone name components/pairs.py as their
    kernel module (the grid's kernels are not compiled); the episodes equal, to the bit, those of
    a kernel built from their general modules, which take the every-pair path there too."""
    import copy

    from swarmlab.components.grid import GRID_MIN_AGENTS
    from swarmlab.core.episode import Episode

    ep, _ = episode_for(["world.ticks=200", "fitness.window=100", "sensor.p_false_positive=0.05"])
    assert ep.world.kernel_module == ep.sensor.kernel_module == "swarmlab.components.pairs"
    assert not ep.world.stateful and not ep.sensor.stateful and ep.sensor.memory == 0
    world, sensor = copy.copy(ep.world), copy.copy(ep.sensor)
    world.kernel_module, world.stateful = "swarmlab.components.world", True
    sensor.kernel_module, sensor.stateful, sensor.memory = "swarmlab.components.sensors", True, 1
    general = Episode(world, ep.dynamics, sensor, ep.controller, ep.fitness, ep.encoder, ep.decoder, ep.descriptor)
    assert general.kernel is not ep.kernel
    genomes = np.random.default_rng(3).uniform(size=(8, 4))
    small, full = ep.run(genomes, [0, 3], record=True), general.run(genomes, [0, 3], record=True)
    assert np.array_equal(small.trajectory, full.trajectory) and np.array_equal(small.series, full.series)
    big, _ = episode_for([f"world.n_agents={GRID_MIN_AGENTS}", "world.arena_size=2.4"])
    assert big.world.kernel_module == "swarmlab.components.world" and big.world.stateful
    assert big.sensor.kernel_module == "swarmlab.components.sensors" and big.sensor.memory == 1


def test_threads_take_every_group_once():
    """run_threads: however many threads run the kernel, each group is run by exactly one."""
    from numba import njit

    from swarmlab.core.borrow import claim
    from swarmlab.core.episode import run_threads

    @njit(nogil=True)
    def count(hits, next_group):
        while True:
            g = claim(next_group)
            if g >= hits.shape[0]:
                break
            hits[g] += 1

    for threads in (1, 2, 5):
        hits, counter = np.zeros(1000, np.int64), np.zeros(1, np.int64)
        run_threads(count, (hits, counter), threads)
        assert np.all(hits == 1) and counter[0] == 1000 + threads
