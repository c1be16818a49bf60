"""Numba kernels of the particle phase: interpolation, drag and time integration.

Pure, typed, allocation-free, parallel over particles (``prange``); each
particle's sub-steps run inside one pass with its state in registers, as
``shared/design/PERFORMANCE.md`` advises. Shapes: positions, velocities
``(3, n)``; the grid velocity the interpolations read is point-major,
``(N, N, N, 3)`` on the points ``x_j = j dx`` (:func:`point_major`): the three
components of a grid point lie side by side, so a stencil point is one load of
one cache line, not three (measured: the tricubic interpolation 1.45 times
faster than from the fluid's ``(3, N, N, N)``, with the same values).

Codes (the component registries in :mod:`stocoll.particles` map names to them):
interpolation 0 trilinear, 1 tricubic Lagrange (4x4x4); drag 0 Stokes,
1 Schiller–Naumann; integrator 0 Verlet, 1 exponential.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

_PAR = dict(cache=True, parallel=True, nogil=True, fastmath=False)
_INL = dict(cache=True, inline="always")

TRILINEAR, TRICUBIC = 0, 1
STOKES, SCHILLER_NAUMANN = 0, 1
VERLET, EXPONENTIAL = 0, 1


@njit(**_INL)
def _cell(x, inv_dx, n):
    """Cell index ``i`` with ``x_i <= x < x_i+1`` and the fraction ``t`` in [0, 1), for ``x`` in [0, L)."""
    s = x * inv_dx
    i = int(s)  # truncation is floor here: positions are kept in [0, L)
    t = s - i
    if i >= n:  # x * inv_dx rounded up to N
        i -= n
    return i, t


def point_major(u: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """The grid velocity ``u`` (3, m0, m1, m2) [m/s] as the interpolations read it: (m0, m1, m2, 3), C order
    (into ``out`` when given, of that shape)."""
    if out is None:
        out = np.empty(u.shape[1:] + (3,))
    _point_major(u, out)
    return out


@njit(**_PAR)
def _point_major(u, out):
    for i in prange(u.shape[1]):
        for j in range(u.shape[2]):
            for k in range(u.shape[3]):
                out[i, j, k, 0] = u[0, i, j, k]
                out[i, j, k, 1] = u[1, i, j, k]
                out[i, j, k, 2] = u[2, i, j, k]


def whole_frame(n: int) -> np.ndarray:
    """The frame of a whole periodic field of ``n`` points per side (see :func:`_local`)."""
    return np.array([n, 0, 0, 0], dtype=np.int64)


@njit(**_INL)
def _local(i, origin, m, n):
    """Index in an array holding the grid points ``origin .. origin + m - 1`` of a periodic axis of ``n`` points.

    The whole axis (``origin = 0``, ``m = n``) wraps periodically; a rank's block
    with its ghost layer (``origin`` = first ghost point, which may be negative)
    holds every point a stencil of one of its particles touches, periodic
    images included, which the same two comparisons reach.
    """
    li = i - origin
    if li >= m:
        li -= n
    elif li < 0:
        li += n
    return li


@njit(**_INL)
def trilinear(u, x0, x1, x2, inv_dx, frame):
    """Trilinear interpolation of the three components of ``u`` (m0, m1, m2, 3) at a point in [0, L)^3.

    ``frame = (N, origin_0, origin_1, origin_2)``: ``u`` holds the grid points from
    the origins on (:func:`_local`); ``(N, 0, 0, 0)`` for the whole field.
    """
    n = frame[0]
    i, tx = _cell(x0, inv_dx, n)
    j, ty = _cell(x1, inv_dx, n)
    k, tz = _cell(x2, inv_dx, n)
    m0, m1, m2 = u.shape[0], u.shape[1], u.shape[2]
    i1 = _local(i + 1, frame[1], m0, n)
    j1 = _local(j + 1, frame[2], m1, n)
    k1 = _local(k + 1, frame[3], m2, n)
    i = _local(i, frame[1], m0, n)
    j = _local(j, frame[2], m1, n)
    k = _local(k, frame[3], m2, n)
    wx0, wy0, wz0 = 1.0 - tx, 1.0 - ty, 1.0 - tz
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
    for a in range(2):
        ia = i if a == 0 else i1
        wa = wx0 if a == 0 else tx
        for b in range(2):
            jb = j if b == 0 else j1
            wab = wa * (wy0 if b == 0 else ty)
            for c in range(2):
                kc = k if c == 0 else k1
                w = wab * (wz0 if c == 0 else tz)
                r0 += w * u[ia, jb, kc, 0]
                r1 += w * u[ia, jb, kc, 1]
                r2 += w * u[ia, jb, kc, 2]
    return r0, r1, r2


@njit(**_INL)
def _lagrange4(t):
    """Cubic Lagrange weights on the nodes -1, 0, 1, 2 at ``t`` in [0, 1)."""
    tm1 = t - 1.0
    tm2 = t - 2.0
    tp1 = t + 1.0
    return (-t * tm1 * tm2 / 6.0, tp1 * tm1 * tm2 / 2.0, -tp1 * t * tm2 / 2.0, tp1 * t * tm1 / 6.0)


@njit(**_INL)
def _tricubic_row(u, ia, jb, k0, k1, k2, k3, wab, wz, r0, r1, r2):
    """The four points ``k0..k3`` of the stencil row ``(ia, jb)`` of :func:`tricubic`, weights ``wab wz[c]``,
    added to ``(r0, r1, r2)`` in that order."""
    w = wab * wz[0]
    r0 += w * u[ia, jb, k0, 0]
    r1 += w * u[ia, jb, k0, 1]
    r2 += w * u[ia, jb, k0, 2]
    w = wab * wz[1]
    r0 += w * u[ia, jb, k1, 0]
    r1 += w * u[ia, jb, k1, 1]
    r2 += w * u[ia, jb, k1, 2]
    w = wab * wz[2]
    r0 += w * u[ia, jb, k2, 0]
    r1 += w * u[ia, jb, k2, 1]
    r2 += w * u[ia, jb, k2, 2]
    w = wab * wz[3]
    r0 += w * u[ia, jb, k3, 0]
    r1 += w * u[ia, jb, k3, 1]
    r2 += w * u[ia, jb, k3, 2]
    return r0, r1, r2


@njit(**_INL)
def _tricubic_plane(u, ia, j0, j1, j2, j3, k0, k1, k2, k3, wa, wy, wz, r0, r1, r2):
    """The sixteen points of the stencil plane ``ia`` of :func:`tricubic`, rows ``j0..j3`` in order."""
    r0, r1, r2 = _tricubic_row(u, ia, j0, k0, k1, k2, k3, wa * wy[0], wz, r0, r1, r2)
    r0, r1, r2 = _tricubic_row(u, ia, j1, k0, k1, k2, k3, wa * wy[1], wz, r0, r1, r2)
    r0, r1, r2 = _tricubic_row(u, ia, j2, k0, k1, k2, k3, wa * wy[2], wz, r0, r1, r2)
    r0, r1, r2 = _tricubic_row(u, ia, j3, k0, k1, k2, k3, wa * wy[3], wz, r0, r1, r2)
    return r0, r1, r2


@njit(**_INL)
def tricubic(u, x0, x1, x2, inv_dx, frame):
    """Third-order (tricubic Lagrange, 4x4x4 stencil) periodic interpolation, as in the paper's DPS.

    ``u`` (m0, m1, m2, 3) and ``frame`` as for :func:`trilinear`. The value is
    ``sum_a sum_b sum_c (wx_a wy_b) wz_c u[a, b, c]``, added point by point in
    that order. The stencil is written out plane by plane and row by row, with
    its twelve indices found once: loops over the weight tuples would index
    them by a variable (a jump table per point) and wrap each index again at
    every point.
    """
    n = frame[0]
    m0, m1, m2 = u.shape[0], u.shape[1], u.shape[2]
    i, tx = _cell(x0, inv_dx, n)
    j, ty = _cell(x1, inv_dx, n)
    k, tz = _cell(x2, inv_dx, n)
    wx = _lagrange4(tx)
    wy = _lagrange4(ty)
    wz = _lagrange4(tz)
    o0, o1, o2 = frame[1], frame[2], frame[3]
    j0, j1 = _local(j - 1, o1, m1, n), _local(j, o1, m1, n)
    j2, j3 = _local(j + 1, o1, m1, n), _local(j + 2, o1, m1, n)
    k0, k1 = _local(k - 1, o2, m2, n), _local(k, o2, m2, n)
    k2, k3 = _local(k + 1, o2, m2, n), _local(k + 2, o2, m2, n)
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
    r0, r1, r2 = _tricubic_plane(u, _local(i - 1, o0, m0, n), j0, j1, j2, j3, k0, k1, k2, k3, wx[0], wy, wz,
                                 r0, r1, r2)
    r0, r1, r2 = _tricubic_plane(u, _local(i, o0, m0, n), j0, j1, j2, j3, k0, k1, k2, k3, wx[1], wy, wz,
                                 r0, r1, r2)
    r0, r1, r2 = _tricubic_plane(u, _local(i + 1, o0, m0, n), j0, j1, j2, j3, k0, k1, k2, k3, wx[2], wy, wz,
                                 r0, r1, r2)
    r0, r1, r2 = _tricubic_plane(u, _local(i + 2, o0, m0, n), j0, j1, j2, j3, k0, k1, k2, k3, wx[3], wy, wz,
                                 r0, r1, r2)
    return r0, r1, r2


@njit(**_INL)
def interpolate_one(u, frame, x0, x1, x2, inv_dx, interpolation):
    if interpolation == TRICUBIC:
        return tricubic(u, x0, x1, x2, inv_dx, frame)
    return trilinear(u, x0, x1, x2, inv_dx, frame)


#: Schiller–Naumann correction ``0.15 Re^0.687`` tabulated on ``Re = j / SN_TABLE_RESOLUTION``
#: for ``Re`` up to ``SN_TABLE_MAX``: a linear look-up replaces ``exp`` and ``log`` on the
#: critical path of every sub-step (measured: 24 -> 39 million sub-steps/s, trilinear).
#: Linear interpolation error on ``f_D``: below 1.5e-5 for ``Re >= SN_TABLE_EXACT_BELOW``
#: (where the exact power is used instead) and below 1e-7 for ``Re >= 1``.
SN_TABLE_RESOLUTION = 256.0
SN_TABLE_MAX = 128.0
SN_TABLE_EXACT_BELOW = 1.0 / 64.0


def schiller_naumann_correction(re_p):
    """``f_D - 1 = 0.15 Re_p^0.687`` of the Schiller–Naumann drag (paper Eq. 10), elementwise."""
    return 0.15 * re_p**0.687


SN_TABLE = schiller_naumann_correction(np.arange(int(SN_TABLE_MAX * SN_TABLE_RESOLUTION) + 2) / SN_TABLE_RESOLUTION)


@njit(**_INL)
def drag_factor(re_p, law):
    """``f_D``: 1 (Stokes) or ``1 + 0.15 Re_p^0.687`` (Schiller–Naumann, paper Eq. 10)."""
    if law == SCHILLER_NAUMANN:
        if re_p <= 0.0:
            return 1.0
        if re_p < SN_TABLE_EXACT_BELOW or re_p >= SN_TABLE_MAX:
            return 1.0 + 0.15 * math.exp(0.687 * math.log(re_p))
        s = re_p * SN_TABLE_RESOLUTION
        j = int(s)
        t = s - j
        a = SN_TABLE[j]
        return 1.0 + a + t * (SN_TABLE[j + 1] - a)
    return 1.0


@njit(**_INL)
def _periodic(x, length):
    if x >= length:
        x -= length
        if x >= length:
            x = x % length
    elif x < 0.0:
        x += length
        if x < 0.0:
            x = x % length
    if x >= length:  # -tiny + L rounds to L
        x = 0.0
    return x


@njit(cache=True, nogil=True)
def interpolate_subset(u, frame, x, idx, inv_dx, interpolation, out):
    """``out[:, p] = u(x[:, p])`` for the particles ``p`` in ``idx`` (after collisions moved them); ``u``
    point-major (:func:`point_major`)."""
    for m in range(idx.size):
        p = idx[m]
        r0, r1, r2 = interpolate_one(u, frame, x[0, p], x[1, p], x[2, p], inv_dx, interpolation)
        out[0, p] = r0
        out[1, p] = r1
        out[2, p] = r2


@njit(**_PAR)
def interpolate(u, frame, x, inv_dx, interpolation, out):
    """Fluid velocity at every particle: ``out[:, p] = u(x[:, p])``, ``u`` point-major (:func:`point_major`;
    ``frame`` as for :func:`trilinear`)."""
    for p in prange(x.shape[1]):
        r0, r1, r2 = interpolate_one(u, frame, x[0, p], x[1, p], x[2, p], inv_dx, interpolation)
        out[0, p] = r0
        out[1, p] = r1
        out[2, p] = r2


@njit(**_PAR)
def interpolate_departure(u, frame, x, uf, dt, length, inv_dx, interpolation, out):
    """The field at the semi-Lagrangian departure points: ``out[:, p] = u(x_p - u_f,p dt)`` [m/s], the point
    taken back into [0, L)^3, where the fluid now at ``x_p`` was ``dt`` [s] earlier to first order (``u_f``
    (3, n) [m/s] the fluid velocity at ``x``; ``u`` point-major, ``frame`` as for :func:`trilinear`)."""
    for p in prange(x.shape[1]):
        d0 = _periodic(x[0, p] - uf[0, p] * dt, length)
        d1 = _periodic(x[1, p] - uf[1, p] * dt, length)
        d2 = _periodic(x[2, p] - uf[2, p] * dt, length)
        r0, r1, r2 = interpolate_one(u, frame, d0, d1, d2, inv_dx, interpolation)
        out[0, p] = r0
        out[1, p] = r1
        out[2, p] = r2


@njit(**_INL)
def push_one(x0, x1, x2, v0, v1, v2, f0, f1, f2, u, frame, inv_dx, length, inv_tau_stokes, re_coef, dt, interpolation, law,
             integrator, g0, g1, g2):
    """One sub-step of one particle (see :func:`advance`): returns ``(x', v', u_f(x'))`` as nine floats.
    ``(g0, g1, g2)`` [m/s^2]: the body acceleration (gravity less buoyancy), constant over the sub-step."""
    w0 = f0 - v0
    w1 = f1 - v1
    w2 = f2 - v2
    fd = drag_factor(re_coef * math.sqrt(w0 * w0 + w1 * w1 + w2 * w2), law)
    inv_tau = fd * inv_tau_stokes
    if integrator == EXPONENTIAL:
        # dv/dt = (u_f + g tau - v) / tau: relaxation towards a = u_f + g tau (without gravity the same
        # operations as without the term, so one-way results keep their bits)
        a0 = f0 + g0 / inv_tau
        a1 = f1 + g1 / inv_tau
        a2 = f2 + g2 / inv_tau
        w0 = a0 - v0
        w1 = a1 - v1
        w2 = a2 - v2
        e = math.exp(-dt * inv_tau)
        g = (1.0 - e) / inv_tau
        x0 = _periodic(x0 + a0 * dt - w0 * g, length)
        x1 = _periodic(x1 + a1 * dt - w1 * g, length)
        x2 = _periodic(x2 + a2 * dt - w2 * g, length)
        v0 = a0 - w0 * e
        v1 = a1 - w1 * e
        v2 = a2 - w2 * e
        f0, f1, f2 = interpolate_one(u, frame, x0, x1, x2, inv_dx, interpolation)
    else:
        c = 0.5 * dt * inv_tau
        h = c * dt
        q = 0.5 * dt * dt
        x0 = _periodic(x0 + v0 * dt + h * w0 + q * g0, length)
        x1 = _periodic(x1 + v1 * dt + h * w1 + q * g1, length)
        x2 = _periodic(x2 + v2 * dt + h * w2 + q * g2, length)
        f0, f1, f2 = interpolate_one(u, frame, x0, x1, x2, inv_dx, interpolation)
        den = 1.0 / (1.0 + c)
        v0 = (v0 + c * (w0 + f0) + g0 * dt) * den
        v1 = (v1 + c * (w1 + f1) + g1 * dt) * den
        v2 = (v2 + c * (w2 + f2) + g2 * dt) * den
    return x0, x1, x2, v0, v1, v2, f0, f1, f2


#: the ``gravity`` and ``impulse`` arguments of :func:`advance` for a one-way cloud without a body force
NO_GRAVITY = np.zeros(3)
NO_IMPULSE = np.zeros((3, 0))


@njit(**_INL)
def add_impulse(impulse, p, dv0, dv1, dv2, g0, g1, g2, dt):
    """``impulse[:, p] += dv - g dt``: the velocity change of a push less the body force's, the drag's part
    [m/s] (with ``impulse`` of zero length, nothing: a one-way cloud)."""
    if impulse.shape[1] > 0:
        impulse[0, p] += dv0 - g0 * dt
        impulse[1, p] += dv1 - g1 * dt
        impulse[2, p] += dv2 - g2 * dt


#: particles advanced together through all sub-steps: their state stays in L1 (a chunk of 9 x 256
#: doubles is 18 KB) while the innermost loop runs over independent particles, so the core overlaps
#: their interpolation gathers and drag arithmetic (one particle at a time is latency-bound)
CHUNK = 256


@njit(**_PAR)
def advance(x, v, uf, u, frame, inv_dx, length, inv_tau_stokes, re_coef, dt, substeps, interpolation, law, integrator,
            gravity, impulse):
    """Advance every particle by ``substeps`` sub-steps of ``dt`` on the frozen grid velocity ``u``
    (point-major, :func:`point_major`).

    Equation of motion (paper Eqs. 6–10, with a body force): ``dx/dt = v``,
    ``dv/dt = (u_f - v) / tau_p + g'``, ``tau_p = tau_stokes / f_D(Re_p)``,
    ``Re_p = re_coef |u_f - v|``, given per particle (arrays of length n) as
    ``inv_tau_stokes = 18 mu_f / (rho_p d^2)`` [1/s] and ``re_coef = rho_f d / mu_f``
    [s/m]; ``gravity`` (3,) = ``g' = g (1 - rho_f / rho_p)`` [m/s^2] (zeros without).

    Integrators, per sub-step with ``u_f`` and ``tau_p`` taken at its start:

    - Verlet (velocity Verlet with the drag at the new position taken
      implicitly in ``v'``): ``x' = x + v dt + a dt^2/2``, ``a = (u_f - v)/tau + g'``;
      ``v' = (v + dt/2 (u_f/tau + u_f(x')/tau - v/tau) + g' dt) / (1 + dt/(2 tau))``; one
      interpolation per sub-step (at ``x'``, reused by the next sub-step).
    - exponential (exact for frozen ``u_f``, ``tau_p`` and ``g'``), with ``a = u_f + g' tau``:
      ``v' = a + (v - a) e``, ``x' = x + a dt + (v - a) tau (1 - e)``, ``e = exp(-dt/tau)``.

    ``uf`` must hold the fluid velocity at ``x`` on entry (see :func:`interpolate`);
    on return it holds it at the final position, so the statistics see ``v`` and
    ``u_f`` at the same point, and ``x`` is in [0, L)^3. ``frame`` says which grid
    points ``u`` holds (:func:`trilinear`). ``impulse`` (3, n) or (3, 0): when not
    empty, each particle's drag velocity change over the sub-steps is added to it
    (:func:`add_impulse`; a two-way coupled cloud's momentum given to the fluid is
    minus its mass times that).
    """
    npart = x.shape[1]
    nchunks = (npart + CHUNK - 1) // CHUNK
    g0, g1, g2 = gravity[0], gravity[1], gravity[2]
    for ch in prange(nchunks):
        lo = ch * CHUNK
        hi = min(lo + CHUNK, npart)
        for _ in range(substeps):
            for p in range(lo, hi):
                r = push_one(x[0, p], x[1, p], x[2, p], v[0, p], v[1, p], v[2, p], uf[0, p], uf[1, p], uf[2, p],
                             u, frame, inv_dx, length, inv_tau_stokes[p], re_coef[p], dt, interpolation, law, integrator,
                             g0, g1, g2)
                add_impulse(impulse, p, r[3] - v[0, p], r[4] - v[1, p], r[5] - v[2, p], g0, g1, g2, dt)
                x[0, p] = r[0]
                x[1, p] = r[1]
                x[2, p] = r[2]
                v[0, p] = r[3]
                v[1, p] = r[4]
                v[2, p] = r[5]
                uf[0, p] = r[6]
                uf[1, p] = r[7]
                uf[2, p] = r[8]


#: fewest planes of axis 0 in a slab of :func:`spread`: a particle's stencil reaches 1 plane below its cell
#: and 2 above, so two slabs with a whole slab between them never touch the same grid point
SPREAD_SLAB = 4


@njit(**_INL)
def _spread_one(x0, x1, x2, q0, q1, q2, frame, inv_dx, interpolation, out):
    """One particle's ``q`` onto the grid points of its stencil (the transpose of its interpolation)."""
    n = frame[0]
    m0, m1, m2 = out.shape[1], out.shape[2], out.shape[3]
    i, tx = _cell(x0, inv_dx, n)
    j, ty = _cell(x1, inv_dx, n)
    k, tz = _cell(x2, inv_dx, n)
    if interpolation == TRICUBIC:
        wx = _lagrange4(tx)
        wy = _lagrange4(ty)
        wz = _lagrange4(tz)
        for a in range(4):
            ia = _local(i + a - 1, frame[1], m0, n)
            for b in range(4):
                jb = _local(j + b - 1, frame[2], m1, n)
                wab = wx[a] * wy[b]
                for c in range(4):
                    kc = _local(k + c - 1, frame[3], m2, n)
                    w = wab * wz[c]
                    out[0, ia, jb, kc] += w * q0
                    out[1, ia, jb, kc] += w * q1
                    out[2, ia, jb, kc] += w * q2
    else:
        for a in range(2):
            ia = _local(i + a, frame[1], m0, n)
            wa = 1.0 - tx if a == 0 else tx
            for b in range(2):
                jb = _local(j + b, frame[2], m1, n)
                wab = wa * (1.0 - ty if b == 0 else ty)
                for c in range(2):
                    kc = _local(k + c, frame[3], m2, n)
                    w = wab * (1.0 - tz if c == 0 else tz)
                    out[0, ia, jb, kc] += w * q0
                    out[1, ia, jb, kc] += w * q1
                    out[2, ia, jb, kc] += w * q2


@njit(**_PAR)
def midpoints(start, x, length):
    """In place, ``start <- start + (x - start)/2`` taken the short way across the periodic boundary and
    wrapped into [0, L): the midpoint of each particle's path from ``start`` to ``x`` (3, n)."""
    half = 0.5 * length
    for p in prange(x.shape[1]):
        for a in range(3):
            d = x[a, p] - start[a, p]
            if d > half:
                d -= length
            elif d < -half:
                d += length
            start[a, p] = _periodic(start[a, p] + 0.5 * d, length)


@njit(**_PAR)
def spread(x, q, scale, frame, inv_dx, interpolation, out):
    """``out[:, grid] += scale W(grid - x_p) q[:, p]``: each particle's vector ``q`` (3, n) onto the grid points
    ``frame`` says ``out`` (3, m0, m1, m2) holds, with the weights ``W`` of the interpolation (the
    transpose of :func:`trilinear` or :func:`tricubic`). The weights of a particle sum to one, so
    ``sum(out)`` grows by ``sum(q)`` exactly (to round-off): momentum spread this way is conserved.

    Parallel without races and in a fixed order: the particles are grouped (stably) by slabs of axis 0,
    an even number of them, each at least ``SPREAD_SLAB`` planes thick; slabs of one parity are separated
    by a whole slab of the other (across the periodic boundary too), so they never touch the same grid
    point and run concurrently, even ones first. Every grid point receives its additions in the same order
    whatever the thread count.
    """
    n = frame[0]
    m0 = out.shape[1]
    npart = x.shape[1]
    nslab = max(1, (m0 // SPREAD_SLAB) // 2 * 2)
    slab = np.empty(npart, dtype=np.int64)
    starts = np.zeros(nslab + 1, dtype=np.int64)
    for p in range(npart):
        i, _ = _cell(x[0, p], inv_dx, n)
        s = _local(i, frame[1], m0, n) * nslab // m0
        slab[p] = s
        starts[s + 1] += 1
    for s in range(nslab):
        starts[s + 1] += starts[s]
    order = np.empty(npart, dtype=np.int64)
    fill = starts[:-1].copy()
    for p in range(npart):
        s = slab[p]
        order[fill[s]] = p
        fill[s] += 1
    for parity in range(2):
        for h in prange((nslab + 1) // 2):
            s = 2 * h + parity
            if s >= nslab:
                continue
            for r in range(starts[s], starts[s + 1]):
                p = order[r]
                _spread_one(x[0, p], x[1, p], x[2, p], scale * q[0, p], scale * q[1, p], scale * q[2, p], frame,
                            inv_dx, interpolation, out)


@njit(cache=True, nogil=True)
def cell_order(x, inv_dx, n):
    """Permutation sorting particles by grid cell (counting sort, O(n)); stable, so deterministic.

    Cells are numbered ``(i N + j) N + k``; particles of a cell keep their order.
    Sorted particles gather neighbouring grid values from cache.
    """
    npart = x.shape[1]
    ncell = n * n * n
    counts = np.zeros(ncell + 1, dtype=np.int64)
    cell = np.empty(npart, dtype=np.int64)
    for p in range(npart):
        i, _ = _cell(x[0, p], inv_dx, n)
        j, _ = _cell(x[1, p], inv_dx, n)
        k, _ = _cell(x[2, p], inv_dx, n)
        c = (i * n + j) * n + k
        cell[p] = c
        counts[c + 1] += 1
    for c in range(ncell):
        counts[c + 1] += counts[c]
    order = np.empty(npart, dtype=np.int64)
    for p in range(npart):
        c = cell[p]
        order[counts[c]] = p
        counts[c] += 1
    return order


@njit(cache=True, nogil=True)
def random_nonoverlapping(candidates, radii, length, cells_per_side, wanted):
    """Random sequential addition of spheres without overlap in a periodic cube.

    ``candidates`` (m, 3) holds positions in [0, 1)^3 (scaled by ``length``) of
    spheres of ``radii`` (m,) [m], tried in order; one is kept when no accepted
    sphere has its centre within the sum of their radii (periodic minimum
    image). Neighbours come from a linked cell list of ``cells_per_side^3``
    cells of side >= the largest diameter. Stops after ``wanted`` acceptances.
    Returns the accepted positions (3, k) and the number of candidates used; the
    caller checks ``k``.
    """
    m = candidates.shape[0]
    nc = cells_per_side
    side = length / nc
    head = -np.ones(nc * nc * nc, dtype=np.int64)
    nxt = -np.ones(wanted, dtype=np.int64)
    out = np.empty((3, wanted), dtype=np.float64)
    kept = np.empty(wanted, dtype=np.float64)
    k = 0
    used = 0
    for q in range(m):
        if k >= wanted:
            break
        used = q + 1
        px = candidates[q, 0] * length
        py = candidates[q, 1] * length
        pz = candidates[q, 2] * length
        rq = radii[q]
        ci = min(int(px / side), nc - 1)
        cj = min(int(py / side), nc - 1)
        ck = min(int(pz / side), nc - 1)
        ok = True
        for a in range(-1, 2):
            ia = (ci + a) % nc
            for b in range(-1, 2):
                jb = (cj + b) % nc
                for c in range(-1, 2):
                    kc = (ck + c) % nc
                    o = head[(ia * nc + jb) * nc + kc]
                    while o >= 0 and ok:
                        dx = out[0, o] - px
                        dy = out[1, o] - py
                        dz = out[2, o] - pz
                        dx -= length * np.rint(dx / length)
                        dy -= length * np.rint(dy / length)
                        dz -= length * np.rint(dz / length)
                        dist = kept[o] + rq
                        if dx * dx + dy * dy + dz * dz < dist * dist:
                            ok = False
                        o = nxt[o]
        if ok:
            out[0, k] = px
            out[1, k] = py
            out[2, k] = pz
            kept[k] = rq
            cell = (ci * nc + cj) * nc + ck
            nxt[k] = head[cell]
            head[cell] = k
            k += 1
    return out[:, :k].copy(), used
