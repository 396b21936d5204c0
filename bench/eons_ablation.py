"""EONS ablation: variants x seeds under one budget of simulated episodes.

    python bench/eons_ablation.py --variant paper --seeds 0 1 2 3 4
    python bench/eons_ablation.py --variant robust --seeds 0 1 2 3 4 --full --heldout 100
    python bench/eons_ablation.py --table            # the table of every result recorded so far

Each (variant, seed) runs the experiment loop of `python -m swarmlab` (ask -> evaluate on the
epoch's training spawns -> tell) in this process and counts simulated episodes
(candidates x spawns, every epoch). It records, per epoch, the best training fitness, the best
score on training spawn 0 among the candidates of that epoch, and the number of distinct
networks (structure only, and structure with every parameter). A run stops when the next
epoch would pass the budget (default 30,000 episodes = 3 x the paper's 100-epoch run), or
(without --full) as soon as a candidate reaches the target on spawn 0 (default 0.9877, the
symbolic controller's training-spawn score). With --heldout N the best network of the run is
scored on spawns 1..N. Results append to OUT/<variant>.jsonl (one line per seed).

Variants are lists of command-line overrides (VARIANTS below); `--set k=v ...` adds more.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGET = 0.9877  # symbolic controller (CMA-ES, paper settings) on training spawn 0
BUDGET = 30_000  # 3 x (100 candidates x 1 spawn x 100 epochs)

RESTART = ["experiment=paper_snn", "optimizer.restart_patience=20", "optimizer.restart_min_delta=1e-3"]
RESTART3 = ["experiment=ablation_rate3", *RESTART[1:]]
RACE = [*RESTART, "spawns.validation=2000..2008", "spawns.validate_top=10", "spawns.race=true"]
VARIANTS: dict[str, list[str]] = {
    "paper": ["experiment=paper_snn"],
    "paper_rate3": ["experiment=ablation_rate3"],
    # restarts alone (the first snn_robust)
    "restart20": ["experiment=paper_snn", "optimizer.restart_patience=20", "optimizer.restart_min_delta=1e-3"],
    "restart20_rate3": RESTART3,
    # restarts + racing the 10 best on the 9 validation spawns 2000..2008 (the recorded results of
    # race10x4, race10x9 and the race10x9fixed* variants drew their racing spawns from 1000..1999
    # per seed, a mechanism racing no longer has)
    "race10x9fixed": [*RACE],
    # + parameter steps instead of redraws, and restarts only below 1e-4 of progress in 20 epochs
    "race10x9fixed_polish": [*RACE, "optimizer.param_step=0.02", "optimizer.restart_min_delta=1e-4"],
    # racing only networks that already score 0.95 on spawn 0
    "race10x9fixed_min95": [*RACE, "spawns.validate_min=0.95"],
    # + a population that already scores 0.95 is refined, never restarted
    "race10x9fixed_min95_refine": [*RACE, "spawns.validate_min=0.95", "optimizer.restart_below=0.95"],
    "race10x9fixed_min90_rate3": [*RESTART3, *RACE[len(RESTART):], "spawns.validate_min=0.90"],
    "robust": ["experiment=snn_robust"],  # = race10x9fixed_min95_refine
    "robust_rate3": ["experiment=snn_robust_rate3"],  # = race10x9fixed_min90_rate3
}


def structure_key(net) -> tuple:
    return (tuple(sorted(net.nodes)), tuple(sorted(net.edges)))


def genotype_key(net) -> tuple:
    return (tuple(sorted((k, tuple(v)) for k, v in net.nodes.items())),
            tuple(sorted((k, tuple(v)) for k, v in net.edges.items())))


def run_one(overrides: list[str], seed: int, budget: int, target: float, full: bool, heldout: int,
            threads: int) -> dict:
    from swarmlab.core import registry
    from swarmlab.core.assembly import (
        build_episode,
        check_compatible,
        component_configs,
        compose,
        spawns_of,
    )
    from swarmlab.run.spawns import max_epoch_episodes, score_epoch

    cfg = compose([*overrides, f"seed={seed}", "~reporter.mlflow", f"evaluator.threads={threads}"])
    sets = spawns_of(cfg)
    configs = component_configs(cfg)
    check_compatible(configs)
    episode = build_episode(configs)
    evaluator = registry.evaluators.build(configs["evaluator"])
    opt = registry.optimizers.build(configs["optimizer"], controller=episode.controller, seed=seed,
                                    template=episode.controller)
    episodes, epoch, reached = 0, 0, None
    log = []
    t0 = time.perf_counter()
    while epoch < int(cfg.epochs):
        genomes = opt.ask()
        if episodes + max_epoch_episodes(sets, len(genomes)) > budget:  # as max_episodes in a run
            break
        scored = score_epoch(evaluator, episode, genomes, sets, epoch, seed)
        opt.tell(genomes, scored.fitness)
        episodes += scored.episodes
        epoch += 1
        spawns = scored.spawns
        s0 = float(scored.scores[:, spawns.index(0)].max()) if 0 in spawns else float("nan")
        rec = {"epoch": epoch, "episodes": episodes, "best": float(scored.fitness.max()),
               "best_so_far": float(opt.best[1]), "spawn0": s0,
               "structures": len({structure_key(g) for g in genomes}),
               "genotypes": len({genotype_key(g) for g in genomes})}
        rec.update({k: v for k, v in opt.epoch_stats().items() if k in ("restarts", "mutation_scale")})
        log.append(rec)
        if epoch % 25 == 0:
            print(f"  seed {seed} epoch {epoch}: episodes {episodes}, best spawn 0 {max(r['spawn0'] for r in log):.4f}, "
                  f"best fitness {rec['best_so_far']:.4f}, structures {rec['structures']}, "
                  f"restarts {rec.get('restarts', 0)}, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
        if reached is None and s0 >= target:
            reached = {"epoch": epoch, "episodes": episodes}
            if not full:
                break
    out = {"overrides": overrides, "seed": seed, "budget": budget, "target": target, "reached": reached,
           "epochs": epoch, "episodes": episodes, "best_fitness": float(opt.best[1]),
           "best_spawn0": max(r["spawn0"] for r in log), "seconds": round(time.perf_counter() - t0, 1),
           "log": log}
    best = opt.best[0]
    out["best_network"] = episode.controller.genome_to_json(best)
    if heldout:
        sc = episode.run([best], spawn_seeds=list(range(1, heldout + 1))).scores[0]
        out["heldout_mean"] = float(sc.mean())
        out["heldout_median"] = float(np.median(sc))
        out["best_network_spawn0"] = float(episode.run([best], spawn_seeds=[0]).scores[0, 0])
    return out


def table(out_dir: Path) -> str:
    rows = [("| variant | target on spawn 0 | seeds reaching it | median episodes to reach | per seed: episodes (epochs), "
             "or the best spawn-0 score [result network: spawn 0 / held-out] | held-out mean |"), "|---|---|---|---|---|---|"]
    for path in sorted(out_dir.glob("*.jsonl")):
        runs = {}
        for line in path.read_text().splitlines():
            r = json.loads(line)
            runs[r["seed"]] = r  # the last line of a seed wins
        if not runs:
            continue
        hit = [r for r in runs.values() if r["reached"]]
        # median over all seeds, a seed that never reached it counting as above the budget
        eps = sorted(r["reached"]["episodes"] if r["reached"] else float("inf") for r in runs.values())
        med = eps[len(eps) // 2] if len(eps) % 2 else (eps[len(eps) // 2 - 1] + eps[len(eps) // 2]) / 2
        med_s = f"{med:,.0f}" if np.isfinite(med) else "> budget"
        cells = []
        for s in sorted(runs):
            r = runs[s]
            if r["reached"]:
                cell = f"s{s}: {r['reached']['episodes']:,} ({r['reached']['epoch']})"
            else:
                cell = f"s{s}: - ({r['best_spawn0']:.4f})"
            if "heldout_mean" in r:  # the run's result network: spawn 0 / held-out mean
                cell += f" [{r['best_network_spawn0']:.4f} / {r['heldout_mean']:.4f}]"
            cells.append(cell)
        ho = [r["heldout_mean"] for r in runs.values() if "heldout_mean" in r]
        ho_s = f"{np.mean(ho):.4f}" if ho else ""
        target = next(iter(runs.values()))["target"]
        rows.append(f"| {path.stem} | {target} | {len(hit)} / {len(runs)} | {med_s} | {'; '.join(cells)} | {ho_s} |")
    return "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", default="paper")
    ap.add_argument("--set", nargs="*", default=[], help="extra overrides, key=value")
    ap.add_argument("--name", help="result file name (default: the variant)")
    ap.add_argument("--seeds", nargs="*", type=int, default=[0, 1, 2, 3, 4])
    ap.add_argument("--budget", type=int, default=BUDGET)
    ap.add_argument("--target", type=float, default=TARGET)
    ap.add_argument("--full", action="store_true", help="run the whole budget, not only until the target")
    ap.add_argument("--heldout", type=int, default=0, help="score the best network on spawns 1..N")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--out", type=Path, default=ROOT / "outputs" / "eons_ablation")
    ap.add_argument("--table", action="store_true")
    a = ap.parse_args()
    if a.table:
        print(table(a.out))
        return
    overrides = [*VARIANTS.get(a.variant, [f"experiment={a.variant}"]), *a.set, "epochs=100000"]
    a.out.mkdir(parents=True, exist_ok=True)
    path = a.out / f"{a.name or a.variant}.jsonl"
    for s in a.seeds:
        r = run_one(overrides, s, a.budget, a.target, a.full, a.heldout, a.threads)
        with open(path, "a") as f:
            f.write(json.dumps(r) + "\n")
        reach = f"reached at {r['reached']['episodes']} episodes (epoch {r['reached']['epoch']})" if r["reached"] \
            else f"not reached (best spawn 0 {r['best_spawn0']:.4f})"
        ho = f", held-out {r['heldout_mean']:.4f}" if "heldout_mean" in r else ""
        print(f"{path.stem} seed {s}: {reach}, best fitness {r['best_fitness']:.4f}{ho}, {r['seconds']} s", flush=True)


if __name__ == "__main__":
    main()
