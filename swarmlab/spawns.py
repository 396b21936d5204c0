"""Training spawns per epoch.

By default (the paper's) every epoch trains on the fixed `world.spawn_seeds`. With
`spawns_per_epoch = k > 0` each epoch adds k spawn seeds drawn without replacement from the
pool `spawn_pool_start .. spawn_pool_start + spawn_pool_size - 1`; the draw depends only on
(run seed, epoch), so a resumed run sees the same spawns. The pool starts at 1000 so the
training spawns stay apart from the held-out spawns 1..100 of `swarmlab.evaluate`.
"""
from __future__ import annotations

import numpy as np


def epoch_spawns(base, epoch: int, seed: int, per_epoch: int = 0, pool_start: int = 1000,
                 pool_size: int = 1000) -> list[int]:
    """The spawn seeds of this epoch: base (a list, or a world config with spawn_seeds) plus the draw."""
    base = [int(s) for s in getattr(base, "spawn_seeds", base)]
    if per_epoch <= 0:
        return base
    pool = [s for s in range(pool_start, pool_start + pool_size) if s not in base]
    if per_epoch > len(pool):
        raise ValueError(f"spawns_per_epoch = {per_epoch} exceeds the {len(pool)} spawns of the pool")
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed), int(epoch), 0x5BA1])))
    return base + [pool[i] for i in sorted(rng.choice(len(pool), size=per_epoch, replace=False))]
