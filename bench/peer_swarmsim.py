"""Peer benchmark: RobotSwarmSimulator (PyPI ``swarmsim``) episode time and circliness.

Builds the paper's milling task in swarmsim, the pure-Python simulator that Zhu et al. used, and
runs complete episodes with a binary controller:

    (v, w) = (v_a, w_a) while the agent's cone sensor sees another agent, else (v_b, w_b).

World (paper Table I): N = 10 MazeAgents (swarmsim's unicycle agent, flockbot radius 0.075 m) spawned
uniformly in a 1.2 m x 1.2 m square with uniform random headings (swarmsim's UniformAgentSpawner with
``avoid_overlap``), dt = 1/7.5 s, T = 1000 ticks, binary BinaryFOVSensor with range 3.6 m and a total
field of view of 0.4 rad (half-angle ``theta`` = 0.2 rad), no walls, no sensor noise.  The spawn seed
is the world seed; swarmsim derives the spawner's and every agent's random streams from it, so an
episode is a deterministic function of (seed, actions).

Measured:

* ``ms_per_episode``: wall time of one complete episode, *including* world construction and
  spawning (``RectangularWorld(config)`` + ``setup()``) and all 1000 ``world.step()`` calls with the
  circliness metric being updated every tick; imports are excluded and nothing is rendered.  The
  figure is the minimum over ``--episodes`` repeats of every seed (CPU time of the process, so
  other processes on the machine do not count), after one untimed warm-up
  episode (swarmsim fills its type registry lazily on first use, which costs about 0.4 s once).
  ``ms_construct`` and ``ms_steps`` split that median into its two parts.
* ``circliness``: per seed, swarmsim's ``Circliness(avg_history_max=450)`` metric value at the end
  of the episode, which is what the paper-era training code returned as the fitness:
  1 - max(mean fatness, mean tangentness) over the last 450 ticks.

Controls are clipped to |v| <= 0.2 m/s, |w| <= 2.0 rad/s here (swarmsim itself does not clip).
swarmsim's own semantics are kept as they are: agents are stepped one after another (act, move
along an exact constant-(v, w) arc, push only the stepped agent out of overlaps, sense), so later
agents sense earlier agents' new positions; the sensor counts another agent whose centre is within
range and either lies between the cone's edge rays or has an edge ray passing within its radius.

Run with the separate Python >= 3.12 environment that holds swarmsim (it does not use swarmlab):

    /path/to/swarmsim-venv/bin/python bench/peer_swarmsim.py --seeds 1,2,3,4,5,6,7,8,9,10 --json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from importlib.metadata import version

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # swarmsim imports pygame; never open a window
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

from swarmsim.metrics.Circliness import Circliness  # noqa: E402
from swarmsim.world.RectangularWorld import RectangularWorld, RectangularWorldConfig  # noqa: E402

# Paper Table I (Zhu et al.) and swarmsim's flockbot body.
N_AGENTS = 10
SPAWN_W = 1.2  # m, side of the spawn square
DT = 1 / 7.5  # s
TICKS = 1000
WINDOW = 450  # ticks averaged by circliness
SENSOR_RANGE = 3.6  # m
SENSOR_FOV = 0.4  # rad, total opening of the cone
AGENT_RADIUS = 0.075  # m
V_MAX = 0.2  # m/s
W_MAX = 2.0  # rad/s

MILLING = (0.1, 0.0, 0.14, -0.4)  # v_a, w_a (sensor sees), v_b, w_b (sensor sees nothing)


def clip(x: float, bound: float) -> float:
    return max(-bound, min(bound, x))


def world_config(seed: int, actions: tuple[float, float, float, float]) -> RectangularWorldConfig:
    """The milling world for one spawn seed, with the binary controller ``actions``."""
    v_a, w_a, v_b, w_b = actions
    seen = [clip(v_a, V_MAX), clip(w_a, W_MAX)]
    unseen = [clip(v_b, V_MAX), clip(w_b, W_MAX)]
    agent = {
        "type": "MazeAgent",
        "agent_radius": AGENT_RADIUS,
        # swarmsim's BinaryController returns `a` when the sensor reads 0 and `b` when it reads 1.
        "controller": {"type": "BinaryController", "a": unseen, "b": seen, "sensor_id": 0},
        "sensors": [{"type": "BinaryFOVSensor", "theta": SENSOR_FOV / 2, "distance": SENSOR_RANGE}],
    }
    spawner = {
        "type": "UniformAgentSpawner",
        "n": N_AGENTS,
        "agent": agent,
        "region": [[0.0, 0.0], [SPAWN_W, SPAWN_W]],
        "facing": "random",
        "avoid_overlap": True,
        "mode": "oneshot",
    }
    return RectangularWorldConfig(
        size=(SPAWN_W, SPAWN_W),  # only sets the metric's unused normalising radius: the plane has no walls
        time_step=DT,
        seed=seed,
        collide_walls=False,
        spawners=[spawner],
        metrics=[Circliness(history=TICKS, avg_history_max=WINDOW)],
    )


def episode(seed: int, actions: tuple[float, float, float, float]) -> tuple[float, float, float]:
    """Run one episode; return (circliness, construction seconds, stepping seconds)."""
    config = world_config(seed, actions)  # metric objects are fresh for every episode
    t0 = time.process_time()
    world = RectangularWorld(config)
    world.setup()  # adds the metric and spawns the agents
    t1 = time.process_time()
    for _ in range(TICKS):
        world.step()
    t2 = time.process_time()
    assert len(world.population) == N_AGENTS
    (metric,) = world.metrics
    return float(metric.value), t1 - t0, t2 - t1


def parse_actions(text: str) -> tuple[float, float, float, float]:
    values = tuple(float(v) for v in text.split(","))
    if len(values) != 4:
        raise argparse.ArgumentTypeError("expected four numbers: v_a,w_a,v_b,w_b")
    return values  # type: ignore[return-value]


def parse_seeds(text: str) -> list[int]:
    return [int(s) for s in text.split(",") if s.strip()]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=3, help="timed repeats of every seed (default 3)")
    parser.add_argument("--seeds", type=parse_seeds, default=[1, 2, 3], help="spawn seeds, comma list (default 1,2,3)")
    parser.add_argument("--actions", type=parse_actions, default=MILLING,
                        help="v_a,w_a,v_b,w_b in m/s and rad/s (default the milling controller 0.1,0.0,0.14,-0.4)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    args = parser.parse_args(argv)
    if args.episodes < 1 or not args.seeds:
        parser.error("need --episodes >= 1 and at least one seed")

    episode(args.seeds[0], args.actions)  # untimed warm-up: swarmsim fills its type registry on first use

    circliness: list[float] = []
    construct: list[float] = []
    steps: list[float] = []
    for seed in args.seeds:
        values = set()
        for _ in range(args.episodes):
            value, t_construct, t_steps = episode(seed, args.actions)
            values.add(value)
            construct.append(t_construct)
            steps.append(t_steps)
        if len(values) != 1:
            raise RuntimeError(f"seed {seed}: repeated episodes disagree: {sorted(values)}")
        circliness.append(values.pop())
        if not args.json:
            print(f"seed {seed:>4}: circliness {circliness[-1]:.4f}", flush=True)

    totals = [c + s for c, s in zip(construct, steps)]
    result = {
        "ms_per_episode": 1e3 * min(totals),
        "ms_construct": 1e3 * statistics.median(construct),
        "ms_steps": 1e3 * statistics.median(steps),
        "episodes_timed": len(totals),
        "circliness": circliness,
        "mean": statistics.fmean(circliness),
        "seeds": args.seeds,
        "actions": list(args.actions),
        "swarmsim_version": version("swarmsim"),
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(f"swarmsim {result['swarmsim_version']}: {result['ms_per_episode']:.0f} ms per episode "
              f"({result['ms_construct']:.1f} ms construction + {result['ms_steps']:.0f} ms for {TICKS} ticks, "
              f"median of {len(totals)}); circliness mean {result['mean']:.4f} over {len(circliness)} seeds")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
