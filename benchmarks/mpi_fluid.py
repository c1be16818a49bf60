"""The LES step on MPI ranks against one rank: speed-up and the share of the transforms.

    python benchmarks/mpi_fluid.py [--sizes 64 128] [--steps 10] [--threads 1]      # one rank
    mpiexec -n 2 python benchmarks/mpi_fluid.py [--sizes 64 128] [--steps 10]        # two ranks

For each grid size it prints, measured in the same process: the time of one
LES step (Smagorinsky, triggered forcing, RK3; median of ``steps``), the time
of one distributed forward + inverse transform of one field (best of 10), the
step's transforms times that, and the rest (kernels, reductions). On one rank
the serial backend runs with ``--threads`` workers. Run both commands and
divide: the speed-up of 2 ranks over 1 rank x 1 thread is the ratio of the
step times (the same machine, one run after the other).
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


def measure(n: int, steps: int, threads: int, comm) -> dict:
    box = PeriodicBox(2 * np.pi, n)
    whole = SpectralGrid(box)
    backend = DistributedBackend(whole, comm) if comm.size > 1 else SerialBackend(whole, threads=threads)
    grid = backend.grid
    solver = FluidSolver(grid, backend, 0.005, Smagorinsky(0.12, box.spacing),
                         TriggeredForcing(0.5, 1.0, 2.5, 0.3, seed=4), dt=0.005)
    solver.set_state(random_isotropic(grid, 0.5, 3.0, seed=1, backend=backend if grid.is_block else None))
    solver.step()  # plans and compilation
    times = []
    t_before = backend.transforms
    for _ in range(steps):
        comm.barrier()
        t0 = time.perf_counter()
        solver.step()
        comm.barrier()
        times.append(time.perf_counter() - t0)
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
    step = statistics.median(times)
    return {"n": n, "step": step, "fft": fft, "transforms": per_step, "fft_share": per_step * fft / step}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[64, 128])
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    comm = world()
    how = f"{comm.size} ranks x 1 thread" if comm.size > 1 else f"1 rank x {args.threads} thread(s)"
    if comm.is_root:
        print(f"LES step (Smagorinsky, triggered forcing, RK3), {how}")
        print(f"{'N':>5} {'step ms':>9} {'FFT ms':>8} {'transforms':>10} {'FFT share':>9}")
    for n in args.sizes:
        m = measure(n, args.steps, args.threads, comm)
        if comm.is_root:
            print(f"{m['n']:5d} {1e3 * m['step']:9.1f} {1e3 * m['fft']:8.2f} {m['transforms']:10.0f} "
                  f"{m['fft_share']:9.2f}")


if __name__ == "__main__":
    main()
