"""Particle step time on MPI ranks: case-I particles without collisions, with DPS and with CSOP-LFA.

    python benchmarks/mpi_particles.py [--count 625000] [--steps 4]                 # one rank
    mpiexec -n 2 python benchmarks/mpi_particles.py [--count 625000] [--steps 4]    # two ranks

    mpiexec -n 2 python benchmarks/mpi_particles.py --independent                  # the machine's ceiling

The paper's case-I spheres (656 um, 25 kg/m^3, volume fraction 0.044 at 624 270) on a frozen 64^3 random
field with |u| <= 1 m/s, 10 sub-steps per step of 6.75e-4 s (the paper's). Prints per cloud the wall
seconds per fluid step (the slowest rank), the ratio to the collision-free push in the same run, the
share of the step spent in communication (ghost layers, migration, DPS halos and outcomes, the stochastic
models' reductions; waiting for the other ranks included) and the bytes a rank sends per step.
``--independent``: every rank runs the whole cloud alone, all at once, without communication; the ceiling
of the speed-up on P ranks is ``P t_alone / t_together`` (``t_alone`` from the one-rank command).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from stocoll.collisions import CSOP, DeterministicCollisions
from stocoll.grid import PeriodicBox, SpectralGrid
from stocoll.kernels import kernel_backend
from stocoll.parallel import world
from stocoll.particles import Mover, ParticlePhase, make_cloud

L, N, DT, D, RHO_P = 0.128, 64, 6.75e-4, 6.56e-4, 25.0


def frozen_field() -> np.ndarray:
    rng = np.random.default_rng(7)
    c = np.zeros((3, N, N, N // 2 + 1), complex)
    c[:, :6, :6, :6] = rng.standard_normal((3, 6, 6, 6)) + 1j * rng.standard_normal((3, 6, 6, 6))
    u = np.fft.irfftn(c, s=(N, N, N), axes=(1, 2, 3))
    return u / np.abs(u).max()


def step_seconds(count: int, steps: int, comm, independent: bool = False) -> tuple[dict, dict, dict]:
    """``(seconds, communication, sent)`` per cloud: wall seconds per fluid step (the slowest rank), the share
    of it in communication and the bytes a rank sends per step; ``independent``: each rank the whole cloud."""
    u = frozen_field()
    domain, local = None, u
    distributed = comm.size > 1 and not independent
    if distributed:
        from stocoll.backend.distributed import DistributedBackend
        from stocoll.particles.domain import BlockDomain

        backend = DistributedBackend(SpectralGrid(PeriodicBox(L, N)), comm, "slab")
        domain = BlockDomain(comm, backend.physical_blocks, N, L, interpolations=(1,))
        local = u[(slice(None),) + backend.grid.physical_slices]
    local = np.ascontiguousarray(local)
    models = {"push": None, "dps": DeterministicCollisions(),
              "csop-lfa": CSOP(frequency="lfa", number_density="local", lagrangian_time=0.024, r_fp=0.82,
                                  stream="csop-lfa")}
    seconds, communication, sent = {}, {}, {}
    for name, model in models.items():
        cloud = make_cloud(count, L, D, RHO_P, seed=3, name=name,
                           mover=Mover("schiller_naumann", "tricubic", "verlet"), collisions=model)
        cloud.set_fluid(1.17, 1.72e-5)
        phase = ParticlePhase([cloud], length=L, grid_points=N, dt=DT, substeps=10, sort_every=10,
                              kernels=kernel_backend(), domain=domain)
        phase.initialize(local)
        phase.advance(local, 0)  # compile and warm
        comm.barrier()
        comm.clock.reset()
        t = time.perf_counter()
        for step in range(1, steps + 1):
            phase.advance(local, step)
        elapsed = time.perf_counter() - t
        talk, nbytes = (comm.clock.seconds, comm.clock.bytes) if distributed else (0.0, 0)
        comm.barrier()
        seconds[name] = comm.allreduce_max(elapsed / steps)
        communication[name] = comm.allreduce_max(talk / elapsed)
        sent[name] = comm.allreduce_max(nbytes / steps)
    return seconds, communication, sent


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=625_000)
    ap.add_argument("--steps", type=int, default=4)
    ap.add_argument("--independent", action="store_true",
                    help="every rank runs the whole cloud alone, all at once (the machine's ceiling)")
    args = ap.parse_args(argv)
    comm = world()
    seconds, communication, sent = step_seconds(args.count, args.steps, comm, args.independent)
    if comm.is_root:
        how = f"{comm.size} independent whole clouds at once" if args.independent else f"{comm.size} rank(s)"
        print(f"{args.count} case-I particles, 64^3 frozen field, 10 sub-steps; {how}")
        for name, s in seconds.items():
            print(f"  {name:9s} {s:8.3f} s per fluid step   {s / seconds['push']:5.2f} x push   "
                  f"communication {communication[name]:5.2f} of the step, {sent[name] / 1e6:7.2f} MB sent per step")


if __name__ == "__main__":
    main()
