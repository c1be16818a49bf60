"""A DPS cloud (case-I-like spheres at volume fraction 0.04) on a frozen field, on the ranks of ``mpiexec``.

Usage: ``mpiexec -n P python tests/mpi/dps_run.py OUT.npz STEPS DECOMPOSITION [HALO_LAYERS]`` (a first halo of
1 layer instead of 2 makes chains reach beyond it, to exercise the widening). Rank 0 writes the cloud's final
state ordered by particle id, the collisions and candidate contacts counted over the ranks, the sub-steps
redone with a wider halo, and the migrations. One process runs the serial case.
"""

import sys

import numpy as np
from particles_run import L, frozen_phase

from stocoll.collisions import DeterministicCollisions
from stocoll.particles import Mover, make_cloud


def main(path, steps, decomposition, halo_layers=2.0):
    # 1 mm spheres, volume fraction 0.04: many collisions per step, chains of them, some across rank boundaries
    cloud = make_cloud(80_000, L, 1.0e-3, 50.0, seed=3, name="dps",
                       mover=Mover("schiller_naumann", "tricubic", "verlet"), collisions=DeterministicCollisions())
    cloud.set_fluid(1.2, 1.8e-5)
    cloud.collisions.halo_layers = halo_layers
    comm, phase, local = frozen_phase([cloud], decomposition, interpolations=(1,))
    collisions = candidates = 0
    for step in range(steps):
        records = phase.advance(local, step)["dps"]
        collisions += comm.allreduce_sum(sum(r.count for r in records))
        candidates += comm.allreduce_sum(sum(r.ghosts for r in records))
    c = phase.clouds[0]
    parts = comm.gather({k: getattr(c, k) for k in ("x", "v", "uf", "ids")}, root=0)
    migrated = comm.allreduce_sum(phase.domain.migrated)
    if comm.is_root:
        ids = np.concatenate([p["ids"] for p in parts])
        order = np.argsort(ids)
        out = {k: np.concatenate([p[k] for p in parts], axis=-1)[..., order] for k in ("x", "v", "uf", "ids")}
        np.savez(path, collisions=collisions, candidates=candidates, migrated=migrated,
                 retries=c.collisions.halo_retries, **out)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3] if len(sys.argv) > 3 else "auto",
         float(sys.argv[4]) if len(sys.argv) > 4 else 2.0)
