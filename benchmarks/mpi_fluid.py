"""The LES step on MPI ranks against one rank: speed-up and the share of the transforms.

    python benchmarks/mpi_fluid.py [--sizes 64 128] [--steps 10] [--threads 1]      # one rank
    mpiexec -n 2 python benchmarks/mpi_fluid.py [--sizes 64 128] [--steps 10]        # two ranks
    mpiexec -n 2 python benchmarks/mpi_fluid.py --independent                         # the machine's ceiling

For each grid size it prints, measured in the same process: the time of one
LES step (Smagorinsky, triggered forcing, RK3; median of ``steps``), the time
of one distributed forward + inverse transform of one field (best of 10), the
step's transforms times that, their share of the step, and the share of the
step spent in communication (the slab transform's all-to-alls and the
reductions, waiting for the other rank included; pencils: mpi4py-fft's own
exchanges are not separated and count as computation). On one rank the serial
backend runs with ``--threads`` workers. Run the commands one after the
other and divide: the speed-up of 2 ranks over 1 rank x 1 thread is the
ratio of the step times.

``--independent`` measures what the machine allows: every rank runs the whole
problem on its own (serial backend, one thread, no communication), all at
once. The ceiling of the speed-up on P ranks is ``P t_alone / t_together``
with ``t_alone`` the 1-rank x 1-thread step: below P when the ranks share
memory bandwidth or caches.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from stocoll.backend import SerialBackend
from stocoll.backend.distributed import DistributedBackend
from stocoll.fluid import FluidSolver
from stocoll.fluid.forcing import TriggeredForcing
from stocoll.fluid.initial import random_isotropic
from stocoll.fluid.sgs import Smagorinsky
from stocoll.grid import PeriodicBox, SpectralGrid
from stocoll.parallel import world


def measure(n: int, steps: int, threads: int, comm, independent: bool = False) -> dict:
    box = PeriodicBox(2 * np.pi, n)
    whole = SpectralGrid(box)
    distributed = comm.size > 1 and not independent
    backend = DistributedBackend(whole, comm) if distributed else SerialBackend(whole, threads=threads)
    grid = backend.grid
    solver = FluidSolver(grid, backend, 0.005, Smagorinsky(0.12, box.spacing),
                         TriggeredForcing(0.5, 1.0, 2.5, 0.3, seed=4), dt=0.005)
    solver.set_state(random_isotropic(grid, 0.5, 3.0, seed=1, backend=backend if grid.is_block else None))
    solver.step()  # plans and compilation
    times = []
    t_before = backend.transforms
    comm.barrier()
    comm.clock.reset()
    for _ in range(steps):
        t0 = time.perf_counter()
        solver.step()
        times.append(time.perf_counter() - t0)
    communication = comm.clock.seconds / sum(times) if distributed else 0.0
    sent = comm.clock.bytes / steps if distributed else 0
    comm.barrier()
    per_step = (backend.transforms - t_before) / steps
    r = backend.empty_physical()
    r[...] = 1.0
    c = backend.empty_spectral()
    pair = []
    for _ in range(10):
        comm.barrier()
        t0 = time.perf_counter()
        backend.forward_one(r, c)
        backend.inverse_one(c, r)
        comm.barrier()
        pair.append(time.perf_counter() - t0)
    fft = min(pair) / 2
    # the slowest rank's median step (a rank ahead waits for it in the next exchange)
    step = comm.allreduce_max(statistics.median(times))
    return {"n": n, "step": step, "fft": comm.allreduce_max(fft), "transforms": per_step,
            "fft_share": per_step * fft / step, "communication": comm.allreduce_max(communication),
            "sent": sent}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[64, 128])
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--independent", action="store_true",
                    help="every rank runs the whole problem alone, all at once (the machine's ceiling)")
    args = ap.parse_args()
    comm = world()
    how = f"{comm.size} ranks x 1 thread" if comm.size > 1 else f"1 rank x {args.threads} thread(s)"
    if args.independent:
        how = f"{comm.size} independent whole problems at once, 1 thread each"
    if comm.is_root:
        print(f"LES step (Smagorinsky, triggered forcing, RK3), {how}")
        print(f"{'N':>5} {'step ms':>9} {'FFT ms':>8} {'transforms':>10} {'FFT share':>9} {'comm share':>10} "
              f"{'MB sent/step':>12}")
    for n in args.sizes:
        m = measure(n, args.steps, args.threads, comm, args.independent)
        if comm.is_root:
            print(f"{m['n']:5d} {1e3 * m['step']:9.1f} {1e3 * m['fft']:8.2f} {m['transforms']:10.0f} "
                  f"{m['fft_share']:9.2f} {m['communication']:10.2f} {m['sent'] / 1e6:12.2f}")


if __name__ == "__main__":
    main()
