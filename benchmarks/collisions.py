"""Cost of deterministic collisions (DPS) per particle sub-step, against the collision-free push.

    python benchmarks/collisions.py [--count 625000] [--alpha 0.044]

Case I particles (d_p = 656 um, rho_p = 25 kg/m^3) at the given volume
fraction in the 64^3 field of ``benchmarks/particles.py``; one sub-step of
dt_f / 10 with the tricubic/Schiller-Naumann/Verlet push, then the DPS
detection and resolution of ``stocoll.collisions.dps``, timed in the same run.
Prints both costs, their ratio, and collisions resolved per second.
(Issue 4 is in progress: the engine is not yet in the simulation loop.)
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from stocoll.collisions.dps import collide_substep
from stocoll.particles import kernels as K
from stocoll.particles import make_cloud

from particles import DT, MU, RHO_F, RHO_P, D, L, field  # noqa: E402  (same directory)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--counts", type=int, nargs="+", default=[625_000, 200_000],
                    help="particle counts (the paper's cases: 625 000 at 0.044, 200 000 at 0.014)")
    ap.add_argument("--steps", type=int, default=10)
    args = ap.parse_args(argv)
    import numba

    from stocoll.simulation import _cpu_name

    print(f"machine: {_cpu_name()}, numba {numba.__version__}, {numba.get_num_threads()} threads")
    u = field(64)
    for count in args.counts:
        measure(u, count, args.steps)


def measure(u, count: int, steps: int) -> None:
    c = make_cloud(count, L, D, RHO_P, seed=2)
    c.set_fluid(RHO_F, MU)
    c.sort_by_cell(64, L)
    K.interpolate(u, c.x, 64 / L, K.TRICUBIC, c.uf)
    c.v[...] = c.uf
    alpha = count * np.pi * D**3 / 6 / L**3
    print(f"{c.count} particles, volume fraction {alpha:.4f}, sub-step {DT:g} s")

    def push():
        K.advance(c.x, c.v, c.uf, u, 64 / L, L, c.inv_tau_stokes, c.re_coef, DT, 1, K.TRICUBIC,
                  K.SCHILLER_NAUMANN, K.VERLET)

    push()
    collide_substep(c.x.copy(), c.x.copy(), c.v.copy(), D, L, DT)  # compile
    t_push = t_dps = 0.0
    collisions = 0
    for _ in range(steps):
        x0 = c.x.copy()
        t0 = time.perf_counter()
        push()
        t1 = time.perf_counter()
        r = collide_substep(x0, c.x, c.v, D, L, DT)
        t2 = time.perf_counter()
        t_push += t1 - t0
        t_dps += t2 - t1
        collisions += r["collisions"]
    n = steps
    print(f"  push (collision-free sub-step)  {t_push / n * 1e3:8.2f} ms")
    print(f"  DPS detection + resolution      {t_dps / n * 1e3:8.2f} ms")
    print(f"  DPS sub-step / push             {(t_push + t_dps) / t_push:8.2f}  (target: 3)")
    print(f"  collisions per sub-step         {collisions / n:8.1f}  ({collisions / t_dps:.3g} resolved per second)")


if __name__ == "__main__":
    main()
