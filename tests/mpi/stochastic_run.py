"""SOP and CSOP clouds (GFA, LFA with local and global n_p, per-cell estimates) on a frozen field, on ranks.

Usage: ``mpiexec -n P python tests/mpi/stochastic_run.py OUT.npz STEPS DECOMPOSITION``. Rank 0 writes every
cloud's final state ordered by particle id, the collisions counted and the model's inputs of the last step.
One process runs the serial case.
"""

import sys

import numpy as np
from particles_run import L, frozen_phase

from stocoll.collisions import CSOP, SOP
from stocoll.particles import Mover, make_cloud

# 2 mm spheres, 4000 per cloud (volume fraction 0.008): about one collision per particle over 30 steps
MODELS = {
    "csop-gfa": lambda: CSOP(frequency="gfa", seed=5, stream="csop-gfa", lagrangian_time=0.02, start_step=5, covariance="project"),
    "csop-lfa-local": lambda: CSOP(frequency="lfa", number_density="local", seed=5, stream="csop-lfa",
                                   lagrangian_time=0.02, start_step=5, covariance="project"),
    "sop-lfa-global": lambda: SOP(frequency="lfa", number_density="global", seed=5, stream="sop-lfa",
                                  lagrangian_time=0.02, start_step=5, covariance="project"),
    "csop-gfa-cells": lambda: CSOP(frequency="gfa", estimates="cells", estimate_cells=2, seed=5, stream="cells",
                                   lagrangian_time=0.02, start_step=5, covariance="project"),
}


def clouds():
    out = []
    for i, (name, model) in enumerate(MODELS.items()):
        c = make_cloud(4000, L, 2.0e-3, 50.0, seed=11 + i, name=name,
                       mover=Mover("schiller_naumann", "tricubic" if i % 2 else "trilinear", "verlet"),
                       collisions=model())
        c.set_fluid(1.2, 1.8e-5)
        out.append(c)
    return out


def main(path, steps, decomposition):
    comm, phase, local = frozen_phase(clouds(), decomposition)
    collisions = {c.name: 0 for c in phase.clouds}
    for step in range(steps):
        records = phase.advance(local, step)
        for name, recs in records.items():
            collisions[name] += comm.allreduce_sum(sum(r.count for r in recs))
    result = {}
    for c in phase.clouds:
        parts = comm.gather({k: getattr(c, k) for k in ("x", "v", "uf", "ids")}, root=0)
        inputs = c.collisions.inputs()
        if comm.is_root:
            ids = np.concatenate([p["ids"] for p in parts])
            order = np.argsort(ids)
            for k in ("x", "v", "uf", "ids"):
                result[f"{c.name}_{k}"] = np.concatenate([p[k] for p in parts], axis=-1)[..., order]
            result[f"{c.name}_collisions"] = collisions[c.name]
            result[f"{c.name}_inputs"] = np.array([inputs[k] for k in sorted(inputs)])
    migrated = comm.allreduce_sum(phase.domain.migrated)
    if comm.is_root:
        np.savez(path, migrated=migrated, **result)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3] if len(sys.argv) > 3 else "auto")
