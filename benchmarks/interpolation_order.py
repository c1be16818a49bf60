"""What bounds the tricubic interpolation: the shipped kernel against the same stencil in other layouts and orders.

    python benchmarks/interpolation_order.py [--count 625000] [--repeats 10]

The shipped kernel (:func:`stocoll.particles.kernels.tricubic`, timed through
:func:`~stocoll.particles.kernels.interpolate`) sums its 64
stencil points in one fixed order, ``r += (w_x w_y w_z) u`` point by point,
which is what keeps every result bit-identical between releases and thread
counts; it reads a point-major field (N, N, N, 4) and is written out plane by
plane and row by row. Timed against it, in the same run and on the same
cell-sorted particles of a 64^3 field: the same sums in the same order from
the fluid's component-major field (3, N, N, N) with loops over the stencil
(the kernel as it was before, same values); the trilinear kernel (8 points);
and two throw-away tricubic kernels that sum in another order, which the
shipped one may not: the 4 points along the last axis first (a short
dependency chain, four independent sums per row), with and without fused
multiply-adds. Prints interpolations per second per thread count, the largest
difference from the shipped kernel over the field's rms, and the triad
bandwidth measured in the same run.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
from numba import njit, prange

from stocoll.particles import kernels as K

from limits import report as limits_report  # noqa: E402  (same directory)
from limits import triad_bandwidth  # noqa: E402


@njit(inline="always")
def tricubic_component_major(u, x0, x1, x2, inv_dx, frame):
    """The shipped stencil and order from a (3, N, N, N) field, with loops over the stencil (the earlier
    kernel, throw-away)."""
    n = frame[0]
    m0, m1, m2 = u.shape[1], u.shape[2], u.shape[3]
    i, tx = K._cell(x0, inv_dx, n)
    j, ty = K._cell(x1, inv_dx, n)
    k, tz = K._cell(x2, inv_dx, n)
    wx = K._lagrange4(tx)
    wy = K._lagrange4(ty)
    wz = K._lagrange4(tz)
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
    for a in range(4):
        ia = K._local(i + a - 1, frame[1], m0, n)
        for b in range(4):
            jb = K._local(j + b - 1, frame[2], m1, n)
            wab = wx[a] * wy[b]
            for c in range(4):
                kc = K._local(k + c - 1, frame[3], m2, n)
                w = wab * wz[c]
                r0 += w * u[0, ia, jb, kc]
                r1 += w * u[1, ia, jb, kc]
                r2 += w * u[2, ia, jb, kc]
    return r0, r1, r2


@njit(inline="always")
def tricubic_last_axis_first(u, x0, x1, x2, inv_dx, frame):
    """The tricubic stencil of a point-major field summed along the last axis first, rows weighted after
    (throw-away)."""
    n = frame[0]
    m0, m1, m2 = u.shape[0], u.shape[1], u.shape[2]
    i, tx = K._cell(x0, inv_dx, n)
    j, ty = K._cell(x1, inv_dx, n)
    k, tz = K._cell(x2, inv_dx, n)
    wx = K._lagrange4(tx)
    wy = K._lagrange4(ty)
    z0, z1, z2, z3 = K._lagrange4(tz)
    k0 = K._local(k - 1, frame[3], m2, n)
    k1 = K._local(k, frame[3], m2, n)
    k2 = K._local(k + 1, frame[3], m2, n)
    k3 = K._local(k + 2, frame[3], m2, n)
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
    for a in range(4):
        ia = K._local(i + a - 1, frame[1], m0, n)
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for b in range(4):
            jb = K._local(j + b - 1, frame[2], m1, n)
            wb = wy[b]
            s0 += wb * ((z0 * u[ia, jb, k0, 0] + z1 * u[ia, jb, k1, 0]) + (z2 * u[ia, jb, k2, 0] + z3 * u[ia, jb, k3, 0]))
            s1 += wb * ((z0 * u[ia, jb, k0, 1] + z1 * u[ia, jb, k1, 1]) + (z2 * u[ia, jb, k2, 1] + z3 * u[ia, jb, k3, 1]))
            s2 += wb * ((z0 * u[ia, jb, k0, 2] + z1 * u[ia, jb, k1, 2]) + (z2 * u[ia, jb, k2, 2] + z3 * u[ia, jb, k3, 2]))
        r0 += wx[a] * s0
        r1 += wx[a] * s1
        r2 += wx[a] * s2
    return r0, r1, r2


def _every(kernel, fastmath=False):
    @njit(parallel=True, fastmath=fastmath)
    def run(u, frame, x, inv_dx, out):
        for p in prange(x.shape[1]):
            r = kernel(u, x[0, p], x[1, p], x[2, p], inv_dx, frame)
            out[0, p] = r[0]
            out[1, p] = r[1]
            out[2, p] = r[2]
    return run


def _shipped(u, frame, x, inv_dx, out):
    """The shipped kernel itself (two points at a time): a ``prange`` loop of single interpolations may be
    vectorized with gathers by the compiler, which on some processors is several times slower."""
    K.interpolate(u, frame, x, inv_dx, K.TRICUBIC, out)


#: name -> (kernel, whether it reads the component-major field)
KERNELS = {
    "tricubic, shipped order": (_shipped, False),
    "tricubic, (3, N, N, N) and loops": (_every(tricubic_component_major), True),
    "tricubic, last axis first": (_every(tricubic_last_axis_first), False),
    "tricubic, last axis first + FMA": (_every(tricubic_last_axis_first, {"contract"}), False),
    "trilinear, shipped": (_every(K.trilinear), False),
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=625_000)
    ap.add_argument("--repeats", type=int, default=10)
    args = ap.parse_args(argv)
    from stocoll.simulation import _cpu_name

    threads = numba.get_num_threads()
    print(f"machine: {_cpu_name()}, numba {numba.__version__}, {threads} threads")
    print(limits_report(triad_bandwidth()))
    n, length = 64, 0.128
    rng = np.random.default_rng(1)
    u = rng.standard_normal((3, n, n, n))
    x = rng.random((3, args.count)) * length
    x = np.ascontiguousarray(x[:, K.cell_order(x, n / length, n)])
    frame = K.whole_frame(n)
    up = K.point_major(u)
    out = {name: np.empty((3, args.count)) for name in KERNELS}
    fields = {name: u if component_major else up for name, (_, component_major) in KERNELS.items()}
    for name, (f, _) in KERNELS.items():
        f(fields[name], frame, x, n / length, out[name])
    ref = out["tricubic, shipped order"]
    for t in sorted({1, threads}):
        numba.set_num_threads(t)
        best = dict.fromkeys(KERNELS, np.inf)
        for _ in range(args.repeats):
            for name, (f, _) in KERNELS.items():
                s = time.perf_counter()
                f(fields[name], frame, x, n / length, out[name])
                best[name] = min(best[name], time.perf_counter() - s)
        print(f"{args.count} cell-sorted points, 64^3 field, {t} thread(s), best of {args.repeats}:")
        for name in KERNELS:
            diff = "" if name.startswith("trilinear") else \
                f"   max |difference| / rms {np.abs(out[name] - ref).max() / ref.std():.1e}"
            print(f"  {name:34s} {args.count / best[name] / 1e6:7.1f} M/s{diff}")


if __name__ == "__main__":
    main()
