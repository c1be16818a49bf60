"""
The paper's flow and particles on MPI ranks
===========================================

The forced LES of the paper's flow (the ``case1`` preset: its 64³ flow with
case-I particles and tracers, here without collisions) on the ranks of
``mpiexec``: the fluid on a slab or pencil decomposition
(:class:`~stocoll.backend.distributed.DistributedBackend`, mpi4py-fft), each
particle on the rank whose block holds it, with the velocity's ghost layer
and the migration between ranks done by
:class:`~stocoll.particles.domain.BlockDomain`. The statistics are reduced
over the ranks and printed by rank 0; they are the same, to round-off, on any
number of ranks (one process without ``mpiexec`` runs the serial backend)::

    apt-get install -y libfftw3-dev && pip install -e ".[mpi]"
    mpiexec -n 4 python examples/mpi_fluid_particles.py [--grid 64] [--count 100000] [--steps 100]
            [--decomposition auto|slab|pencil] [--out history.npz]

The same runs from a configuration with ``mpiexec -n 4 stocoll run case1``
(which also writes the statistics files), with any collision model: see the
MPI page of the documentation. (The docs build shows this script without
running it; the tests run it on 1 and 2 ranks and compare.)
"""

# %%
import argparse
import sys

import numpy as np

from stocoll.backend import SerialBackend
from stocoll.backend.distributed import DistributedBackend
from stocoll.config import config_to_dict, load_config, validate
from stocoll.fluid import FluidSolver
from stocoll.grid import PeriodicBox, SpectralGrid
from stocoll.kernels import kernel_backend
from stocoll.parallel import world
from stocoll.particles import ParticlePhase
from stocoll.particles.domain import BlockDomain
from stocoll.simulation import build_cloud, build_forcing, build_initial_field, build_sgs

parser = argparse.ArgumentParser(description="The paper's flow and particles on MPI ranks")
parser.add_argument("--grid", type=int, default=64, help="grid points per side")
parser.add_argument("--count", type=int, default=100_000, help="case-I particles (the paper: 624 270)")
parser.add_argument("--steps", type=int, default=100, help="fluid steps")
parser.add_argument("--decomposition", default="auto", choices=("auto", "slab", "pencil"))
parser.add_argument("--every", type=int, default=10, help="print the statistics every this many steps")
parser.add_argument("--out", default=None, help="rank 0 writes the statistics' history here (.npz)")
args = parser.parse_args(sys.argv[1:])

comm = world()
d = config_to_dict(load_config("case1", [f"numerics.grid_points={args.grid}"]))
d["particles"][0].pop("volume_fraction")
d["particles"][0]["count"] = args.count
config = validate(d)
n = config.numerics

# %%
# The fluid: one block of the grid per rank
box = PeriodicBox(config.box.length, n.grid_points)
whole = SpectralGrid(box)
backend = (DistributedBackend(whole, comm, args.decomposition) if comm.size > 1
           else SerialBackend(whole, threads=1))
grid = backend.grid  # this rank's block of the wavenumbers and of physical space
fluid = FluidSolver(grid, backend, config.fluid.kinematic_viscosity, build_sgs(config, box), build_forcing(config),
                    n.scheme, n.time_step)
fluid.set_state(build_initial_field(config, grid, backend))  # the same field whatever the rank count

# %%
# The particles: each rank keeps those in its block
clouds = [build_cloud(cc, config) for cc in config.particles]
domain = None
if comm.size > 1:
    domain = BlockDomain(comm, backend.physical_blocks, n.grid_points, box.length,
                         interpolations=[c.mover.codes[0] for c in clouds])
phase = ParticlePhase(clouds, length=box.length, grid_points=n.grid_points, dt=n.time_step,
                      substeps=n.particle_substeps, sort_every=n.particle_sort_every, kernels=kernel_backend(),
                      domain=domain)
phase.initialize(np.ascontiguousarray(fluid.velocity()))


def cloud_energy(cloud) -> float:
    """``q_p^2 = <|v|^2>/2`` over every rank's particles [m^2/s^2]."""
    return comm.allreduce_sum(0.5 * float(np.sum(cloud.v**2))) / comm.allreduce_sum(cloud.v.shape[1])


# %%
# The loop: particles on the frozen field of t_n, then the fluid step (the driver's order)
history = []
for step in range(args.steps):
    phase.advance(np.ascontiguousarray(fluid.velocity()), fluid.step_index)
    fluid.step()
    if fluid.step_index % args.every == 0 or step == args.steps - 1:
        row = [fluid.time, fluid.kinetic_energy(), fluid.resolved_dissipation() + fluid.subgrid_dissipation()]
        row += [cloud_energy(c) for c in phase.clouds]
        history.append(row)
        if comm.is_root:
            print(f"step {fluid.step_index:4d}  t = {row[0]:.4f} s  q_f^2 = {row[1]:.5f} m^2/s^2  "
                  f"eps = {row[2]:.4f} m^2/s^3  " + "  ".join(f"q_p^2[{c.name}] = {q:.5f}"
                                                           for c, q in zip(phase.clouds, row[3:])))

migrated = comm.allreduce_sum(domain.migrated if domain is not None else 0)
if comm.is_root:
    layout = getattr(backend, "process_grid", (1,))
    print(f"{comm.size} rank(s), process grid {tuple(layout)}; {migrated} particle migrations between ranks")
    if args.out:
        np.savez(args.out, history=np.array(history), ranks=comm.size, migrated=migrated,
                 clouds=np.array([c.name for c in phase.clouds]))
