"""Run the forced LES for some steps on the ranks of ``mpiexec`` and write the whole final field (rank 0).

Usage: ``mpiexec -n P python tests/mpi/fluid_run.py OUT.npz STEPS DECOMPOSITION [N]``; with one process
(no launcher) the serial backend runs the same case.
"""

import sys

import numpy as np

from stocoll.backend import SerialBackend
from stocoll.backend.distributed import DistributedBackend
from stocoll.fluid import FluidSolver
from stocoll.fluid.forcing import TriggeredForcing
from stocoll.fluid.initial import random_isotropic
from stocoll.fluid.sgs import Smagorinsky
from stocoll.grid import PeriodicBox, SpectralGrid
from stocoll.parallel import world
from stocoll.statistics.fluid import energy_spectrum


def main(out, steps, decomposition, n=32):
    comm = world()
    box = PeriodicBox(2 * np.pi, n)
    whole = SpectralGrid(box)
    if comm.size > 1:
        backend = DistributedBackend(whole, comm, decomposition)
    else:
        backend = SerialBackend(whole, threads=1)
    grid = backend.grid
    forcing = TriggeredForcing(0.5, 1.0, 2.5, 0.3, seed=4)
    solver = FluidSolver(grid, backend, 0.01, Smagorinsky(0.12, box.spacing), forcing, dt=0.01)
    solver.set_state(random_isotropic(grid, 0.5, 3.0, seed=1, backend=backend if grid.is_block else None))
    energy = []
    comm.clock.reset()
    sent = 0
    for _ in range(steps):
        before = comm.clock.bytes
        solver.step()
        sent = max(sent, comm.clock.bytes - before)  # bytes this rank sends in one step (transforms, reductions)
        energy.append((solver.kinetic_energy(), solver.resolved_dissipation(), solver.subgrid_dissipation(),
                       solver.cfl, forcing.injection))
    c = backend.gather_spectral(solver.c)
    spec = energy_spectrum(solver)
    u = backend.gather_physical(solver.velocity())
    sent = comm.allreduce_max(sent)
    if comm.is_root:
        np.savez(out, c=c, u=u, energy=np.array(energy), spectrum=spec, ranks=comm.size, sent=sent,
                 layout=np.array(getattr(backend, "process_grid", (1,))))


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3], int(sys.argv[4]) if len(sys.argv) > 4 else 32)
