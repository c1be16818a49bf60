"""Particle throughput: sub-steps per second (interpolation + Schiller–Naumann drag + push, all cores).

    python benchmarks/particles.py [--count 625000] [--grid 64] [--scaling]

The fluid field is a turbulent-like random solenoidal 64^3 velocity at the
paper's energy (q_f^2 = 0.135 m^2/s^2); particles are the paper's case I
(d_p = 656 um, rho_p = 25 kg/m^3), 10 sub-steps of dt_f / 10 per call, as
in one fluid step. Prints, per interpolation and integrator, the rate for
particles sorted by grid cell (as the simulation keeps them) and unsorted,
the cost of one re-sort, memory per particle, the speed-up of the sorted push
with the field stored as float32 (``numerics.field_storage``; the float64
push's time over the float32 one's, in pairs timed back to back), and with
``--scaling`` the cost per particle from 50 000 to 2 000 000 particles.
Machine details first.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from stocoll.backend import make_backend
from stocoll.fluid.initial import random_isotropic
from stocoll.grid import PeriodicBox, SpectralGrid
from stocoll.particles import INTEGRATORS, INTERPOLATIONS, make_cloud
from stocoll.particles import kernels as K

from limits import best_time, particle_roofline, triad_bandwidth  # noqa: E402  (same directory)
from limits import report as limits_report  # noqa: E402

L, D, RHO_P, RHO_F, MU = 0.128, 6.56e-4, 25.0, 1.17, 1.72e-5
DT = 6.75e-4 / 10


def case_cloud(u: np.ndarray, count: int, diameter: float = D, length: float = L):
    """Case-I particles (density RHO_P) at random non-overlapping positions in the box of side ``length``,
    sorted by grid cell, moving with the fluid of ``u`` (a field of :func:`field` on that box)."""
    from stocoll.particles import kernels as K
    from stocoll.particles import make_cloud

    n = u.shape[1]
    c = make_cloud(count, length, diameter, RHO_P, seed=2)
    c.set_fluid(RHO_F, MU)
    c.sort_by_cell(n, length)
    K.interpolate(K.point_major(u), K.whole_frame(n), c.x, n / length, K.TRICUBIC, c.uf)
    c.v[...] = c.uf
    return c


def field(n: int, length: float = L) -> np.ndarray:
    """A random solenoidal velocity (3, n, n, n) [m/s] at the paper's energy on the box of side ``length``."""
    grid = SpectralGrid(PeriodicBox(length, n))
    b = make_backend(grid, threads=1)
    c = random_isotropic(grid, 0.135, 300.0, seed=1)
    u = b.empty_physical(3)
    b.inverse(np.array(c, dtype=complex), u)
    return np.ascontiguousarray(u)


def push(cloud, up, scheme: int, integrator: int, substeps: int) -> None:
    """``substeps`` sub-steps of the cloud's particles on the point-major field ``up``, Schiller–Naumann drag."""
    n = up.shape[0]
    K.advance(cloud.x, cloud.v, cloud.uf, up, K.whole_frame(n), n / L, L, cloud.inv_tau_stokes, cloud.re_coef, DT,
              substeps, scheme, K.SCHILLER_NAUMANN, integrator, K.NO_GRAVITY, K.NO_IMPULSE)


def rate(cloud, u, scheme: int, integrator: int, substeps=10) -> float:
    n = u.shape[1]
    up = K.point_major(u)
    K.interpolate(up, K.whole_frame(n), cloud.x, n / L, scheme, cloud.uf)
    cloud.v[...] = cloud.uf
    x0, v0, f0 = cloud.x.copy(), cloud.v.copy(), cloud.uf.copy()

    def call():
        cloud.x[...], cloud.v[...], cloud.uf[...] = x0, v0, f0
        push(cloud, up, scheme, integrator, substeps)

    t_copy = best_time(lambda: (np.copyto(cloud.x, x0), np.copyto(cloud.v, v0), np.copyto(cloud.uf, f0)))
    t = best_time(call) - t_copy
    return cloud.count * substeps / t


def float32_speedup(cloud, u, scheme: int, integrator: int, substeps=10, pairs=9) -> tuple[float, float, float]:
    """``(median, lowest, highest)`` of the float64 push's time over the float32 field's, each of ``pairs``
    pairs timed one right after the other (alternating which goes first), so that the machine's drifts,
    which move the rates of separate runs by tens of per cent here, cancel in each ratio."""
    fields = {np.float64: K.point_major(u), np.float32: K.point_major(u, dtype=np.float32)}
    x0, v0, f0 = cloud.x.copy(), cloud.v.copy(), cloud.uf.copy()

    def timed(up) -> float:
        cloud.x[...], cloud.v[...], cloud.uf[...] = x0, v0, f0
        t0 = time.perf_counter()
        push(cloud, up, scheme, integrator, substeps)
        return time.perf_counter() - t0

    for up in fields.values():
        timed(up)  # compiled and warm
    ratios = []
    for k in range(pairs):
        order = (np.float64, np.float32) if k % 2 == 0 else (np.float32, np.float64)
        t = {dt: timed(fields[dt]) for dt in order}
        ratios.append(t[np.float64] / t[np.float32])
    return float(np.median(ratios)), float(min(ratios)), float(max(ratios))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=625_000)
    ap.add_argument("--grid", type=int, default=64)
    ap.add_argument("--scaling", action="store_true")
    args = ap.parse_args(argv)
    from stocoll.simulation import _cpu_name

    print(f"machine: {_cpu_name()}, numba {numba.__version__}, {numba.get_num_threads()} threads")
    bandwidth = triad_bandwidth()
    roof = particle_roofline(bandwidth)
    print(limits_report(bandwidth))
    u = field(args.grid)
    cloud = make_cloud(args.count, L, D, RHO_P, seed=2)
    cloud.set_fluid(RHO_F, MU)
    print(f"{cloud.count} particles (case I), {args.grid}^3 field, 10 sub-steps, Schiller-Naumann drag")
    print(f"memory per particle: {cloud.nbytes() / cloud.count:.0f} bytes")
    unsorted = {}
    for iname, interp in INTERPOLATIONS.items():
        for gname, integ in INTEGRATORS.items():
            unsorted[(iname, gname)] = rate(cloud, u, interp.code, integ.code)
    t_sort = best_time(lambda: cloud.sort_by_cell(args.grid, L), 3)
    for iname, interp in INTERPOLATIONS.items():
        for gname, integ in INTEGRATORS.items():
            r = rate(cloud, u, interp.code, integ.code)
            med, lo, hi = float32_speedup(cloud, u, interp.code, integ.code)
            print(f"  {iname:9s} {gname:11s} sorted {r / 1e6:6.1f} M sub-steps/s ({r / roof:5.1%} of the roofline)"
                  f"   unsorted {unsorted[(iname, gname)] / 1e6:6.1f} M/s"
                  f"   float32 field, sorted: x{med:.3f} (x{lo:.2f}-x{hi:.2f} over 9 alternated pairs)")
    print(f"  re-sort by cell: {t_sort * 1e3:.1f} ms ({t_sort / (cloud.count * 10) * 1e9:.2f} ns per particle "
          f"sub-step if done every fluid step)")
    if args.scaling:
        print("cost per particle sub-step (sorted, trilinear / tricubic, Verlet):")
        for count in (50_000, 200_000, 625_000, 2_000_000):
            c = make_cloud(count, L, 2.5e-4 if count > 700_000 else D, RHO_P, seed=3)
            c.diameter = D
            c.set_fluid(RHO_F, MU)
            c.sort_by_cell(args.grid, L)
            r1 = rate(c, u, K.TRILINEAR, K.VERLET)
            r3 = rate(c, u, K.TRICUBIC, K.VERLET)
            med, _, _ = float32_speedup(c, u, K.TRICUBIC, K.VERLET)
            print(f"  {count:9d}: {1e9 / r1:6.2f} ns   {1e9 / r3:6.2f} ns   (tricubic, float32 field x{med:.3f})")


if __name__ == "__main__":
    main()
