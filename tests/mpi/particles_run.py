"""Tracers and inertial particles on a frozen random velocity field, on the ranks of ``mpiexec``.

Usage: ``mpiexec -n P python tests/mpi/particles_run.py OUT.npz STEPS DECOMPOSITION``. Rank 0 writes every
cloud's final state ordered by particle id, and the migrations counted. One process runs the serial case.
"""

import sys

import numpy as np

from stocoll.backend.distributed import DistributedBackend
from stocoll.grid import PeriodicBox, SpectralGrid
from stocoll.kernels import kernel_backend
from stocoll.parallel import world
from stocoll.particles import Mover, ParticlePhase, make_cloud
from stocoll.particles.domain import BlockDomain

N, L = 32, 0.128
DT = 2.0e-3


def frozen_field():
    """A smooth random periodic field (3, N, N, N) [m/s], the same on every rank."""
    rng = np.random.default_rng(7)
    c = np.zeros((3, N, N, N // 2 + 1), complex)
    k = 4
    c[:, :k, :k, :k] = rng.standard_normal((3, k, k, k)) + 1j * rng.standard_normal((3, k, k, k))
    u = np.fft.irfftn(c, s=(N, N, N), axes=(1, 2, 3))
    return u / np.abs(u).max()  # |u_i| <= 1 m/s: at most half a cell per step


def clouds():
    out = []
    for name, mover, dens in (("tracers", Mover("stokes", "trilinear", "exponential", tracer=True), 1000.0),
                              ("inertial", Mover("schiller_naumann", "tricubic", "verlet"), 2000.0),
                              ("heavy", Mover("stokes", "trilinear", "verlet"), 8000.0)):
        c = make_cloud(3000, L, 2.0e-4, dens, seed=len(out) + 3, name=name, mover=mover)
        c.set_fluid(1.2, 1.8e-5)
        out.append(c)
    return out


def frozen_phase(clouds, decomposition, interpolations=(0, 1)):
    """``(comm, phase, local)``: the clouds on the frozen field, split over the ranks of ``mpiexec`` (one
    process: the serial case), initialised; ``local`` the rank's block of the field."""
    comm = world()
    u = frozen_field()
    if comm.size > 1:
        backend = DistributedBackend(SpectralGrid(PeriodicBox(L, N)), comm, decomposition)
        domain = BlockDomain(comm, backend.physical_blocks, N, L, interpolations=interpolations)
        local = np.ascontiguousarray(u[(slice(None),) + backend.grid.physical_slices])
    else:
        domain, local = None, u
    phase = ParticlePhase(clouds, length=L, grid_points=N, dt=DT, substeps=4, sort_every=3,
                          kernels=kernel_backend(), domain=domain)
    phase.initialize(local)
    return comm, phase, local


def main(path, steps, decomposition):
    comm, phase, local = frozen_phase(clouds(), decomposition)
    for step in range(steps):
        phase.advance(local, step)
    result = {}
    for c in phase.clouds:
        parts = comm.gather({k: getattr(c, k) for k in ("x", "v", "uf", "ids")}, root=0)
        if comm.is_root:
            ids = np.concatenate([p["ids"] for p in parts])
            order = np.argsort(ids)
            for k in ("x", "v", "uf", "ids"):
                result[f"{c.name}_{k}"] = np.concatenate([p[k] for p in parts], axis=-1)[..., order]
            result[f"{c.name}_counts"] = np.array([p["ids"].size for p in parts])
    migrated = comm.allreduce_sum(phase.domain.migrated)
    if comm.is_root:
        np.savez(path, migrated=migrated, **result)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3] if len(sys.argv) > 3 else "auto")
