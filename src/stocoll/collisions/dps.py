"""Deterministic hard-sphere collisions within a particle sub-step (LES–DPS, paper Sect. 2.3–2.4).

Issue 4, in progress: the detection and time-ordered resolution engine, tested
on hard-sphere gases; not yet wired into the simulation, its config or its
statistics.

Operator splitting, per sub-step of length ``dt``: the particle kernel first
moves every particle from ``x0`` to ``x1`` (drag and push); here that motion is
read as straight lines ``x(t) = x0 + u t``, ``u = (x1 - x0) / dt``, every pair
that comes into contact during the sub-step is found (not only pairs found
overlapping at its end), collisions are resolved in time order, and the
partners of a particle that collided are checked again along its new path,
so chains of collisions inside one sub-step are handled.

1. A linked cell list on ``x0`` with cells of side at least ``d + 2 s``, ``s``
   the largest displacement in the sub-step (times a margin for paths changed
   by collisions), so every pair that can touch lies in neighbouring cells.
2. Candidate contacts of all pairs, each pair once, in two parallel passes
   (count, then fill at prefix-sum offsets: the result does not depend on the
   thread count).
3. Events in time order from a heap; an event is stale when one of its
   particles collided after it was found. A collision moves both particles to
   the contact point, applies the hard-sphere update to their velocities
   ``v``, shifts their path velocity by the same jump, and searches their
   neighbourhoods again for contacts later in the sub-step.

On return ``x1`` and ``v`` of the particles that collided are updated, and the
collision records (time, pair, pre-collision velocities, normal) are in the
returned arrays for the statistics.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numba import njit, prange

from .hard_sphere import collide_pair, contact_time

#: cells are sized for displacements up to this multiple of the largest one before collisions
DISPLACEMENT_MARGIN = 2.0


def cells_per_side(length: float, diameter: float, max_displacement: float) -> int:
    """Cells per side for a sub-step: side >= d + 2 * margin * max displacement, at least 3 cells."""
    side = diameter + 2.0 * DISPLACEMENT_MARGIN * max_displacement
    return max(3, int(length // side))


@njit(cache=True, nogil=True)
def build_cells(x, length, nc, head, nxt):
    """Linked cell list: ``head[cell]`` first particle of the cell, ``nxt[p]`` the next (-1 ends)."""
    side = length / nc
    head[:] = -1
    for p in range(x.shape[1]):
        c = _cell_of(x[0, p], x[1, p], x[2, p], side, nc)
        nxt[p] = head[c]
        head[c] = p


@njit(cache=True, inline="always")
def _cell_of(a, b, c, side, nc):
    i = min(int(a / side), nc - 1)
    j = min(int(b / side), nc - 1)
    k = min(int(c / side), nc - 1)
    return (i * nc + j) * nc + k


@njit(cache=True, inline="always")
def _min_image(d, length):
    if d > 0.5 * length:
        return d - length
    if d < -0.5 * length:
        return d + length
    return d


@njit(cache=True, inline="always")
def _pair_time(p, q, xs, us, ts, t_from, length, dist, dt):
    """First contact of p and q in [t_from, dt] on their current paths ``xs + us (t - ts)``, or -1."""
    r0 = _min_image(xs[0, q] + us[0, q] * (t_from - ts[q]) - xs[0, p] - us[0, p] * (t_from - ts[p]), length)
    r1 = _min_image(xs[1, q] + us[1, q] * (t_from - ts[q]) - xs[1, p] - us[1, p] * (t_from - ts[p]), length)
    r2 = _min_image(xs[2, q] + us[2, q] * (t_from - ts[q]) - xs[2, p] - us[2, p] * (t_from - ts[p]), length)
    w = (us[0, q] - us[0, p], us[1, q] - us[1, p], us[2, q] - us[2, p])
    t = contact_time((r0, r1, r2), w, dist, dt - t_from)
    return t + t_from if t >= 0.0 else -1.0


@njit(cache=True, nogil=True, parallel=True)
def _scan(x0, u, zeros, length, dist, dt, nc, head, nxt, offsets, ev_t, ev_p, ev_q, fill):
    """One pass over all pairs (q > p): count contacts per particle, or write them at ``offsets``."""
    side = length / nc
    n = x0.shape[1]
    for p in prange(n):
        i = min(int(x0[0, p] / side), nc - 1)
        j = min(int(x0[1, p] / side), nc - 1)
        k = min(int(x0[2, p] / side), nc - 1)
        found = 0
        for a in range(-1, 2):
            ia = (i + a) % nc
            for b in range(-1, 2):
                jb = (j + b) % nc
                for c in range(-1, 2):
                    q = head[(ia * nc + jb) * nc + (k + c) % nc]
                    while q >= 0:
                        if q > p:
                            t = _pair_time(p, q, x0, u, zeros, 0.0, length, dist, dt)
                            if t >= 0.0:
                                if fill:
                                    s = offsets[p] + found
                                    ev_t[s] = t
                                    ev_p[s] = p
                                    ev_q[s] = q
                                found += 1
                        q = nxt[q]
        if not fill:
            offsets[p] = found


@njit(cache=True, nogil=True)
def _resolve(x0, x1, v, u, ev_t, ev_p, ev_q, length, dist, dt, mass, restitution, nc, head, nxt,
             rec_t, rec_p, rec_q, rec_v1, rec_v2, rec_k):
    """Time-ordered resolution; returns the number of collisions (records beyond capacity are dropped)."""
    n = x0.shape[1]
    xs = x0.copy()
    us = u.copy()
    ts = np.zeros(n)
    version = np.zeros(n, dtype=np.int64)
    heap = [(ev_t[e], ev_p[e], ev_q[e], np.int64(0), np.int64(0)) for e in range(ev_t.size)]
    if len(heap) == 0:
        return 0
    heapq.heapify(heap)
    side = length / nc
    cap = rec_t.size
    ncoll = 0
    while len(heap) > 0:
        t, p, q, vp, vq = heapq.heappop(heap)
        if vp != version[p] or vq != version[q]:
            continue  # stale: one of them collided since
        # both to the contact point
        for m in (p, q):
            for a in range(3):
                xs[a, m] = xs[a, m] + us[a, m] * (t - ts[m])
            ts[m] = t
        r0 = _min_image(xs[0, q] - xs[0, p], length)
        r1 = _min_image(xs[1, q] - xs[1, p], length)
        r2 = _min_image(xs[2, q] - xs[2, p], length)
        rn = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        k = (r0 / rn, r1 / rn, r2 / rn)
        v1 = (v[0, p], v[1, p], v[2, p])
        v2 = (v[0, q], v[1, q], v[2, q])
        wk_vel = (v1[0] - v2[0]) * k[0] + (v1[1] - v2[1]) * k[1] + (v1[2] - v2[2]) * k[2]
        if wk_vel > 0.0:
            a1, a2 = collide_pair(v1, v2, k, mass, mass, restitution)
            for a in range(3):
                us[a, p] += a1[a] - v1[a]
                us[a, q] += a2[a] - v2[a]
                v[a, p] = a1[a]
                v[a, q] = a2[a]
        else:
            # the paths meet but the end-of-sub-step velocities already separate (drag turned them):
            # reflect the paths only, so the spheres cannot pass through each other
            b1, b2 = collide_pair((us[0, p], us[1, p], us[2, p]), (us[0, q], us[1, q], us[2, q]), k, mass, mass,
                                  restitution)
            for a in range(3):
                us[a, p] = b1[a]
                us[a, q] = b2[a]
        if ncoll < cap:
            rec_t[ncoll] = t
            rec_p[ncoll] = p
            rec_q[ncoll] = q
            for a in range(3):
                rec_v1[a, ncoll] = v1[a]
                rec_v2[a, ncoll] = v2[a]
                rec_k[a, ncoll] = k[a]
        ncoll += 1
        version[p] += 1
        version[q] += 1
        # new contacts of p and q later in the sub-step, against everyone nearby
        for m in (p, q):
            c0 = min(int(((x0[0, m] % length) / side)), nc - 1)
            c1 = min(int(((x0[1, m] % length) / side)), nc - 1)
            c2 = min(int(((x0[2, m] % length) / side)), nc - 1)
            for a in range(-1, 2):
                ia = (c0 + a) % nc
                for b in range(-1, 2):
                    jb = (c1 + b) % nc
                    for c in range(-1, 2):
                        o = head[(ia * nc + jb) * nc + (c2 + c) % nc]
                        while o >= 0:
                            if o != m:
                                t2 = _pair_time(m, o, xs, us, ts, t, length, dist, dt)
                                if t2 >= 0.0 and not (t2 == t and (o == p or o == q)):
                                    lo, hi = (m, o) if m < o else (o, m)
                                    heapq.heappush(heap, (t2, lo, hi, version[lo], version[hi]))
                            o = nxt[o]
    # the particles that collided continue along their new paths to the end of the sub-step
    for m in range(n):
        if version[m] > 0:
            for a in range(3):
                y = xs[a, m] + us[a, m] * (dt - ts[m])
                y = y % length
                x1[a, m] = y if y < length else 0.0
    return ncoll


def collide_substep(x0, x1, v, diameter, length, dt, restitution=1.0, max_records=None):
    """Find and resolve every hard-sphere contact of one sub-step (equal spheres); see the module docstring.

    ``x0``, ``x1``: positions (3, n) at the start and end of the sub-step (in [0, L)); ``v``:
    velocities at the end (3, n), updated in place with ``x1``. Returns a dict with the number of
    collisions and their records (``t``, ``p``, ``q``, pre-collision ``v1``, ``v2``, normal ``k``).
    """
    n = x0.shape[1]
    d = np.asarray(x1 - x0)
    d -= length * np.rint(d / length)  # minimum image of the displacement (periodic wrap in the push)
    u = d / dt
    smax = float(np.sqrt(np.max(np.sum(d * d, axis=0)))) if n else 0.0
    nc = cells_per_side(length, diameter, smax)
    head = np.empty(nc**3, dtype=np.int64)
    nxt = np.empty(n, dtype=np.int64)
    build_cells(x0, length, nc, head, nxt)
    zeros = np.zeros(n)
    counts = np.zeros(n, dtype=np.int64)
    empty_f, empty_i = np.zeros(0), np.zeros(0, dtype=np.int64)
    _scan(x0, u, zeros, length, diameter, dt, nc, head, nxt, counts, empty_f, empty_i, empty_i, False)
    total = int(counts.sum())
    offsets = np.zeros(n, dtype=np.int64)
    offsets[1:] = np.cumsum(counts)[:-1]
    ev_t = np.empty(total)
    ev_p = np.empty(total, dtype=np.int64)
    ev_q = np.empty(total, dtype=np.int64)
    if total:
        _scan(x0, u, zeros, length, diameter, dt, nc, head, nxt, offsets, ev_t, ev_p, ev_q, True)
    cap = max_records if max_records is not None else max(16, 4 * total)
    rec = {"t": np.empty(cap), "p": np.empty(cap, dtype=np.int64), "q": np.empty(cap, dtype=np.int64),
           "v1": np.empty((3, cap)), "v2": np.empty((3, cap)), "k": np.empty((3, cap))}
    ncoll = _resolve(x0, x1, v, u, ev_t, ev_p, ev_q, length, diameter, dt, 1.0, restitution, nc, head, nxt,
                     rec["t"], rec["p"], rec["q"], rec["v1"], rec["v2"], rec["k"])
    kept = min(ncoll, cap)
    out = {key: (a[..., :kept] if a.ndim > 1 else a[:kept]) for key, a in rec.items()}
    out["collisions"] = int(ncoll)
    out["candidates"] = total
    return out
