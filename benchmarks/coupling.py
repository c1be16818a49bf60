"""Cost of two-way coupling per fluid step against the one-way push, with the machine's limits.

    python benchmarks/coupling.py [--count 625000] [--steps 3] [--rounds 3]

625 000 case-I particles (656 um, 25 kg/m^3, tricubic, Schiller–Naumann, Verlet, 10 sub-steps) on a frozen
random 64^3 field of the paper's box. Times one fluid step of the particle phase one-way and two-way (the
drag impulse accumulated in the push, spread onto the grid with the transpose of the tricubic stencil, and
the force's three forward transforms into the fluid's right-hand side), with and without gravity; prints
each as seconds per step (the best of ``rounds`` alternating rounds) and as a ratio to the one-way push,
the spread alone, and the triad bandwidth and the FFT time measured in the same run.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from limits import fft_time, triad_bandwidth  # noqa: E402
from mpi_particles import frozen_field  # noqa: E402  (the same frozen field)

from stocoll.backend import SerialBackend  # noqa: E402
from stocoll.fluid import FluidSolver  # noqa: E402
from stocoll.fluid.forcing import NoForcing  # noqa: E402
from stocoll.fluid.sgs import NoSGS  # noqa: E402
from stocoll.grid import PeriodicBox, SpectralGrid  # noqa: E402
from stocoll.kernels import kernel_backend  # noqa: E402
from stocoll.particles import Mover, ParticlePhase, make_cloud  # noqa: E402
from stocoll.particles.kernels import whole_frame  # noqa: E402
from stocoll.threads import set_threads  # noqa: E402

from mpi_particles import D, DT, L, N, RHO_P  # noqa: E402


def step_seconds(count: int, steps: int, coupling: str, gravity, solver) -> tuple[float, float]:
    """Seconds per fluid step of the phase (and of the force into the fluid), and of the spread alone."""
    u = frozen_field()
    cloud = make_cloud(count, L, D, RHO_P, seed=3, mover=Mover("schiller_naumann", "tricubic", "verlet"),
                       coupling=coupling)
    cloud.set_fluid(1.17, 1.72e-5)
    cloud.set_body_force(gravity, 1.17)
    phase = ParticlePhase([cloud], length=L, grid_points=N, dt=DT, substeps=10, sort_every=10,
                          kernels=kernel_backend())
    phase.initialize(u)
    phase.advance(u, 0)  # compile and warm
    spread = 0.0
    t = time.perf_counter()
    for step in range(1, steps + 1):
        phase.advance(u, step)
        if phase.force is not None:
            solver.set_particle_force(phase.force, phase.mean_force)
    total = (time.perf_counter() - t) / steps
    if cloud.two_way:  # the spread alone, on the last step's impulses
        s0 = time.perf_counter()
        for _ in range(3):
            phase._spread_impulse(cloud, cloud.x.copy(), whole_frame(N))
        spread = (time.perf_counter() - s0) / 3
    return total, spread


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=625_000)
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=3, help="best of this many alternating rounds")
    args = ap.parse_args(argv)
    threads = set_threads(None)
    grid = SpectralGrid(PeriodicBox(L, N))
    solver = FluidSolver(grid, SerialBackend(grid, threads=threads), 1.47e-5, NoSGS(), NoForcing(), dt=DT)
    bandwidth = triad_bandwidth()
    fft = fft_time(N, threads)
    print(f"{args.count} case-I particles, 64^3 frozen field, 10 sub-steps, {threads} thread(s); "
          f"triad {bandwidth / 1e9:.1f} GB/s, 64^3 FFT {1e3 * fft:.2f} ms (forward + inverse average)")
    configs = (("one-way push", "one-way", (0, 0, 0)), ("one-way, gravity", "one-way", (0, 0, -9.81)),
               ("two-way", "two-way", (0, 0, 0)), ("two-way, gravity", "two-way", (0, 0, -9.81)))
    best = {name: (np.inf, np.inf) for name, _, _ in configs}
    for _ in range(args.rounds):  # the configurations alternate, so a slow spell of the machine hits all
        for name, coupling, g in configs:
            t = step_seconds(args.count, args.steps, coupling, np.array(g, float), solver)
            best[name] = (min(best[name][0], t[0]), min(best[name][1], t[1]))
    base = best["one-way push"][0]
    for name, coupling, _ in configs:
        s, spread = best[name]
        extra = f"   spread {spread:.3f} s, force transforms {3 * fft:.4f} s" if coupling == "two-way" else ""
        print(f"  {name:28s} {s:7.3f} s per fluid step   {s / base:4.2f} x push{extra}")

if __name__ == "__main__":
    main()
