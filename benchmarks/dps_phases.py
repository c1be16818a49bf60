"""Where a DPS sub-step spends its time: each phase of the contact search and resolution against the push.

    python benchmarks/dps_phases.py [--count 625000] [--repeats 10]

Case I particles (d_p = 656 um, rho_p = 25 kg/m^3; 625 000 is the paper's
volume fraction 0.044) in the 64^3 field of ``benchmarks/particles.py``. One
sub-step of ``dt_f / 10``: the tricubic/Schiller-Naumann/Verlet push, then the
phases of :func:`stocoll.collisions.dps.collide_substep` timed one by one (path
velocities, the cell sort, the half-shell scan, gathering the events, their
resolution in time order), the collision records, and the fluid seen at the
moved particles; the best of ``repeats`` from the same start, with the triad
bandwidth of the same run and each phase as bytes streamed per second where
it streams.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from stocoll.collisions import dps
from stocoll.collisions.deterministic import _records
from stocoll.particles import kernels as K

from limits import report as limits_report  # noqa: E402  (same directory)
from limits import triad_bandwidth  # noqa: E402
from particles import DT, D, L, case_cloud, field  # noqa: E402  (same directory)


def phases(c, u, ws):
    """One sub-step, phase by phase: a dict of seconds, and the collision count."""
    frame = K.whole_frame(u.shape[1])
    up = K.point_major(u)
    t = {}
    n = c.count
    x0 = ws.x0
    np.copyto(x0, c.x)
    s = time.perf_counter()
    K.advance(c.x, c.v, c.uf, up, frame, u.shape[1] / L, L, c.inv_tau_stokes, c.re_coef, DT, 1, K.TRICUBIC,
              K.SCHILLER_NAUMANN, K.VERLET, K.NO_GRAVITY, K.NO_IMPULSE)
    t["push"] = time.perf_counter() - s
    s = time.perf_counter()
    smax = dps.path_velocity(x0, c.x, DT, L, ws.u)
    ws.radius[:] = 0.5 * D
    ws.mass[:] = 1.0
    nc = dps.cells_per_side(L, D, smax, n)
    ws.cells(nc)
    t["path velocities"] = time.perf_counter() - s
    s = time.perf_counter()
    dps.sort_cells(x0, ws.u, ws.radius, L, nc, ws.cell, ws.start, ws.order, ws.sp, numba.get_num_threads())
    t["cell sort"] = time.perf_counter() - s
    s = time.perf_counter()
    dps._scan_sorted(ws.sp, ws.order, ws.start, L, DT, nc, ws.counts, ws.ev_t, ws.ev_q, False, ws.counts)
    t["half-shell scan"] = time.perf_counter() - s
    s = time.perf_counter()
    counts = ws.counts
    total = int(counts.sum())
    has = np.flatnonzero(counts)
    cc = counts[has]
    ev_p = np.repeat(has, cc)
    slot = np.repeat(has * dps.EVENTS_PER_PARTICLE - np.concatenate([[0], np.cumsum(cc)[:-1]]), cc) + np.arange(total)
    ev_t = ws.ev_t[slot]
    ev_q = ws.ev_q[slot]
    cap = max(16, 4 * total)
    rec = {"t": np.empty(cap), "p": np.empty(cap, dtype=np.int64), "q": np.empty(cap, dtype=np.int64),
           "v1": np.empty((3, cap)), "v2": np.empty((3, cap)), "k": np.empty((3, cap))}
    t["event gather"] = time.perf_counter() - s
    s = time.perf_counter()
    reach = dps.research_cells(L, nc, D, smax)
    ncoll = dps._resolve(x0, c.x, c.v, ws.u, ev_t, ev_p, ev_q, L, ws.radius, DT, ws.mass, 1.0, nc, reach, ws.start,
                         ws.order, ws.sp, ws.xs, ws.us, ws.ts, ws.version, rec["t"], rec["p"], rec["q"],
                         rec["v1"], rec["v2"], rec["k"])
    t["resolution"] = time.perf_counter() - s
    s = time.perf_counter()
    out = {key: (a[..., :ncoll] if a.ndim > 1 else a[:ncoll]) for key, a in rec.items()}
    out["collisions"], out["candidates"] = ncoll, total
    _records(out, c.ids, c.uf, ncoll, 0.0, total, None, 1.0, None)
    t["records"] = time.perf_counter() - s
    s = time.perf_counter()
    moved = np.unique(np.concatenate([out["p"], out["q"]]))
    K.interpolate_subset(up, frame, c.x, moved, u.shape[1] / L, K.TRICUBIC, c.uf)
    t["fluid seen at moved"] = time.perf_counter() - s
    return t, ncoll, nc


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=625_000)
    ap.add_argument("--repeats", type=int, default=10)
    args = ap.parse_args(argv)
    import numba

    from stocoll.simulation import _cpu_name

    print(f"machine: {_cpu_name()}, numba {numba.__version__}, {numba.get_num_threads()} threads")
    triad = triad_bandwidth()
    print(limits_report(triad))
    u = field(64)
    c = case_cloud(u, args.count)
    state = (c.x.copy(), c.v.copy(), c.uf.copy())
    ws = dps.Workspace().ensure(c.count)
    best = {}
    for rep in range(args.repeats + 1):  # the first compiles
        for a, b in zip((c.x, c.v, c.uf), state):
            a[...] = b
        t, ncoll, nc = phases(c, u, ws)
        if rep:
            best = {k: min(best.get(k, np.inf), v) for k, v in t.items()}
    push = best["push"]
    total = sum(best.values())
    print(f"{c.count} particles, d_p {D * 1e6:.0f} um, one sub-step of {DT:g} s, {nc}^3 cells, {ncoll} collisions "
          f"(best of {args.repeats} per phase)")
    for k, v in best.items():
        print(f"  {k:22s} {v * 1e3:7.2f} ms  {v / push:5.2f} x push  {v / total * 100:5.1f} %")
    print(f"  {'all':22s} {total * 1e3:7.2f} ms  {total / push:5.2f} x push")


if __name__ == "__main__":
    main()
