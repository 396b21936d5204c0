"""The compiled batch episode: order within a tick, determinism, evaluators agree."""
import numba
import numpy as np
import pytest

from helpers import episode_for
from swarmlab import registry
from swarmlab.evaluators import JoblibConfig, JoblibEvaluator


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
    ep, _ = episode_for(["world.ticks=200", "fitness.window=100", "world.spawn_seeds=[0,5]"])
    genomes = np.random.default_rng(1).uniform(size=(12, 4))
    numba.set_num_threads(1)
    one = ep.run(genomes)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    many = ep.run(genomes)
    assert np.array_equal(one.series, many.series)
    single = ep.run(genomes[7:8])
    assert np.array_equal(single.series[0], many.series[7])
    assert one.scores.shape == (12, 2) and np.all((one.scores >= 0) & (one.scores <= 1))


def test_joblib_evaluator_bit_identical_to_local():
    ep, _ = episode_for(["world.ticks=150", "fitness.window=50"])
    genomes = list(np.random.default_rng(2).uniform(size=(6, 4)))
    local = registry.evaluators.build({"name": "local"}).evaluate(ep, genomes)
    pool = JoblibEvaluator(JoblibConfig(n_jobs=2)).evaluate(ep, genomes)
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
