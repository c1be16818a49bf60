"""Numba kernels of the particle phase: interpolation, drag and time integration.

Pure, typed, allocation-free, parallel over particles (``prange``); each
particle's sub-steps run inside one pass with its state in registers, as
``shared/design/PERFORMANCE.md`` advises. Shapes: positions, velocities
``(3, n)``; the grid velocity the interpolations read is point-major,
``(N, N, N, 4)`` on the points ``x_j = j dx`` (:func:`point_major`): the three
components of a grid point and a zero pad lie side by side, so a stencil point
is one vector load (:func:`stocoll.particles.simd.point_add`), not three
loads from three arrays.

A sub-step of a chunk of particles runs in three passes (:func:`push_chunk`):
the drag and the new positions, the interpolation at the new positions two
particles at a time, the new velocities. Each particle's operations are those
of :func:`push_one`, in the same order, so the results are the same to the
last bit; the passes let the core work on independent particles at once,
where one particle's sub-step is one long chain of dependent operations.

Codes (the component registries in :mod:`stocoll.particles` map names to them):
interpolation 0 trilinear, 1 tricubic Lagrange (4x4x4); drag 0 Stokes,
1 Schiller–Naumann; integrator 0 Verlet, 1 exponential.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .simd import POINT_WIDTH, point_add

_PAR = dict(cache=True, parallel=True, nogil=True, fastmath=False)
_INL = dict(cache=True, inline="always")
#: the vector stencil's helpers: separate compiled functions, which LLVM inlines (Numba's own inlining of
#: their nested tuples takes minutes to compile)
_VEC = dict(cache=True)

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


def point_major(u: np.ndarray, out: np.ndarray | None = None, dtype=np.float64) -> np.ndarray:
    """The grid velocity ``u`` (3, m0, m1, m2) [m/s] as the interpolations read it: (m0, m1, m2,
    ``POINT_WIDTH``), C order, the three components and a zero (into ``out`` when given, of that shape;
    else a new array of ``dtype``, float64 or float32: each component rounded to nearest once, the
    interpolations' arithmetic float64 either way)."""
    if out is None:
        if np.dtype(dtype) not in (np.dtype(np.float64), np.dtype(np.float32)):
            raise ValueError(f"point_major: dtype = {np.dtype(dtype)}; allowed: float64, float32")
        out = np.empty(u.shape[1:] + (POINT_WIDTH,), dtype=dtype)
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
                out[i, j, k, 3] = 0.0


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


@njit(**_VEC)
def _trilinear_row(u, row, k0, k1, wab, wz0, wz1, r0, r1, r2):
    """The two points of the stencil row at flat offset ``row`` of :func:`trilinear`, weights ``wab wz0`` and
    ``wab wz1``, added to ``(r0, r1, r2)`` in that order."""
    r0, r1, r2 = point_add(r0, r1, r2, wab * wz0, u, row + k0)
    r0, r1, r2 = point_add(r0, r1, r2, wab * wz1, u, row + k1)
    return r0, r1, r2


@njit(**_VEC)
def trilinear(u, x0, x1, x2, inv_dx, frame):
    """Trilinear interpolation of the three components of ``u`` (m0, m1, m2, 4) at a point in [0, L)^3.

    ``frame = (N, origin_0, origin_1, origin_2)``: ``u`` holds the grid points from
    the origins on (:func:`_local`); ``(N, 0, 0, 0)`` for the whole field. The
    value is ``sum_a sum_b sum_c (wx_a wy_b) wz_c u[a, b, c]``, added point by
    point in that order, a point's three components in one vector operation
    (:func:`~stocoll.particles.simd.point_add`).
    """
    n = frame[0]
    i, tx = _cell(x0, inv_dx, n)
    j, ty = _cell(x1, inv_dx, n)
    k, tz = _cell(x2, inv_dx, n)
    m0, m1, m2 = u.shape[0], u.shape[1], u.shape[2]
    s1 = m2 * POINT_WIDTH
    s0 = m1 * s1
    i0 = _local(i, frame[1], m0, n) * s0
    i1 = _local(i + 1, frame[1], m0, n) * s0
    j0 = _local(j, frame[2], m1, n) * s1
    j1 = _local(j + 1, frame[2], m1, n) * s1
    k0 = _local(k, frame[3], m2, n) * POINT_WIDTH
    k1 = _local(k + 1, frame[3], m2, n) * POINT_WIDTH
    wx0, wy0, wz0 = 1.0 - tx, 1.0 - ty, 1.0 - tz
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
    # rows (a, b) = (0, 0), (0, 1), (1, 0), (1, 1), each c = 0 then 1: the order of the sum
    r0, r1, r2 = _trilinear_row(u, i0 + j0, k0, k1, wx0 * wy0, wz0, tz, r0, r1, r2)
    r0, r1, r2 = _trilinear_row(u, i0 + j1, k0, k1, wx0 * ty, wz0, tz, r0, r1, r2)
    r0, r1, r2 = _trilinear_row(u, i1 + j0, k0, k1, tx * wy0, wz0, tz, r0, r1, r2)
    r0, r1, r2 = _trilinear_row(u, i1 + j1, k0, k1, tx * ty, wz0, tz, r0, r1, r2)
    return r0, r1, r2


@njit(**_INL)
def _lagrange4(t):
    """Cubic Lagrange weights on the nodes -1, 0, 1, 2 at ``t`` in [0, 1)."""
    tm1 = t - 1.0
    tm2 = t - 2.0
    tp1 = t + 1.0
    return (-t * tm1 * tm2 / 6.0, tp1 * tm1 * tm2 / 2.0, -tp1 * t * tm2 / 2.0, tp1 * t * tm1 / 6.0)


@njit(**_VEC)
def _stencil_offsets(x, inv_dx, n, origin, m, stride):
    """Flat offsets in ``u`` of the stencil points ``i - 1 .. i + 2`` along one axis of :func:`tricubic`,
    ``i`` the cell of the coordinate ``x`` (:func:`_cell`, :func:`_local`, times the axis' ``stride``)."""
    i, _ = _cell(x, inv_dx, n)
    return (_local(i - 1, origin, m, n) * stride, _local(i, origin, m, n) * stride,
            _local(i + 1, origin, m, n) * stride, _local(i + 2, origin, m, n) * stride)


@njit(**_VEC)
def _stencil_weights(x, inv_dx, n):
    """The four weights along one axis of :func:`tricubic` at the coordinate ``x`` (:func:`_lagrange4`)."""
    _, t = _cell(x, inv_dx, n)
    return _lagrange4(t)


@njit(**_VEC)
def _tricubic_row(u, row, ok, wab, wz, r0, r1, r2):
    """The four points of the stencil row at flat offset ``row`` of :func:`tricubic`, weights ``wab wz[c]``,
    added to ``(r0, r1, r2)`` in that order."""
    r0, r1, r2 = point_add(r0, r1, r2, wab * wz[0], u, row + ok[0])
    r0, r1, r2 = point_add(r0, r1, r2, wab * wz[1], u, row + ok[1])
    r0, r1, r2 = point_add(r0, r1, r2, wab * wz[2], u, row + ok[2])
    r0, r1, r2 = point_add(r0, r1, r2, wab * wz[3], u, row + ok[3])
    return r0, r1, r2


@njit(**_VEC)
def _tricubic_plane(u, plane, oj, ok, wa, wy, wz, r0, r1, r2):
    """The sixteen points of the stencil plane at flat offset ``plane`` of :func:`tricubic`, rows in order."""
    r0, r1, r2 = _tricubic_row(u, plane + oj[0], ok, wa * wy[0], wz, r0, r1, r2)
    r0, r1, r2 = _tricubic_row(u, plane + oj[1], ok, wa * wy[1], wz, r0, r1, r2)
    r0, r1, r2 = _tricubic_row(u, plane + oj[2], ok, wa * wy[2], wz, r0, r1, r2)
    r0, r1, r2 = _tricubic_row(u, plane + oj[3], ok, wa * wy[3], wz, r0, r1, r2)
    return r0, r1, r2


@njit(**_VEC)
def tricubic(u, x0, x1, x2, inv_dx, frame):
    """Third-order (tricubic Lagrange, 4x4x4 stencil) periodic interpolation, as in the paper's DPS.

    ``u`` (m0, m1, m2, 4) and ``frame`` as for :func:`trilinear`. The value is
    ``sum_a sum_b sum_c (wx_a wy_b) wz_c u[a, b, c]``, added point by point in
    that order, a point's three components in one vector operation
    (:func:`~stocoll.particles.simd.point_add`). The stencil is written out plane
    by plane and row by row, with its twelve offsets found once: loops over the
    weight tuples would index them by a variable (a jump table per point).
    """
    n = frame[0]
    m1, m2 = u.shape[1], u.shape[2]
    s1 = m2 * POINT_WIDTH
    oi = _stencil_offsets(x0, inv_dx, n, frame[1], u.shape[0], m1 * s1)
    oj = _stencil_offsets(x1, inv_dx, n, frame[2], m1, s1)
    ok = _stencil_offsets(x2, inv_dx, n, frame[3], m2, POINT_WIDTH)
    wx = _stencil_weights(x0, inv_dx, n)
    wy = _stencil_weights(x1, inv_dx, n)
    wz = _stencil_weights(x2, inv_dx, n)
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
    r0, r1, r2 = _tricubic_plane(u, oi[0], oj, ok, wx[0], wy, wz, r0, r1, r2)
    r0, r1, r2 = _tricubic_plane(u, oi[1], oj, ok, wx[1], wy, wz, r0, r1, r2)
    r0, r1, r2 = _tricubic_plane(u, oi[2], oj, ok, wx[2], wy, wz, r0, r1, r2)
    r0, r1, r2 = _tricubic_plane(u, oi[3], oj, ok, wx[3], wy, wz, r0, r1, r2)
    return r0, r1, r2


@njit(**_VEC)
def _tricubic_row_pair(u, row, ok, wab, wz, r0, r1, r2, rowb, okb, wabb, wzb, q0, q1, q2):
    """:func:`_tricubic_row` of two points at once, their additions interleaved (``r``, ``q`` their sums)."""
    r0, r1, r2 = point_add(r0, r1, r2, wab * wz[0], u, row + ok[0])
    q0, q1, q2 = point_add(q0, q1, q2, wabb * wzb[0], u, rowb + okb[0])
    r0, r1, r2 = point_add(r0, r1, r2, wab * wz[1], u, row + ok[1])
    q0, q1, q2 = point_add(q0, q1, q2, wabb * wzb[1], u, rowb + okb[1])
    r0, r1, r2 = point_add(r0, r1, r2, wab * wz[2], u, row + ok[2])
    q0, q1, q2 = point_add(q0, q1, q2, wabb * wzb[2], u, rowb + okb[2])
    r0, r1, r2 = point_add(r0, r1, r2, wab * wz[3], u, row + ok[3])
    q0, q1, q2 = point_add(q0, q1, q2, wabb * wzb[3], u, rowb + okb[3])
    return r0, r1, r2, q0, q1, q2


@njit(**_VEC)
def _tricubic_plane_pair(u, plane, oj, ok, wa, wy, wz, r0, r1, r2, planeb, pj, pk, wb, vy, vz, q0, q1, q2):
    """:func:`_tricubic_plane` of two points at once (the second's offsets and weights ``planeb, pj, pk,
    wb, vy, vz``)."""
    r0, r1, r2, q0, q1, q2 = _tricubic_row_pair(u, plane + oj[0], ok, wa * wy[0], wz, r0, r1, r2,
                                                planeb + pj[0], pk, wb * vy[0], vz, q0, q1, q2)
    r0, r1, r2, q0, q1, q2 = _tricubic_row_pair(u, plane + oj[1], ok, wa * wy[1], wz, r0, r1, r2,
                                                planeb + pj[1], pk, wb * vy[1], vz, q0, q1, q2)
    r0, r1, r2, q0, q1, q2 = _tricubic_row_pair(u, plane + oj[2], ok, wa * wy[2], wz, r0, r1, r2,
                                                planeb + pj[2], pk, wb * vy[2], vz, q0, q1, q2)
    r0, r1, r2, q0, q1, q2 = _tricubic_row_pair(u, plane + oj[3], ok, wa * wy[3], wz, r0, r1, r2,
                                                planeb + pj[3], pk, wb * vy[3], vz, q0, q1, q2)
    return r0, r1, r2, q0, q1, q2


@njit(**_VEC)
def tricubic_pair(u, x0, x1, x2, y0, y1, y2, inv_dx, frame):
    """:func:`tricubic` at two points ``x`` and ``y``, each summed in its own order as there (the same
    values to the last bit), their additions interleaved: each sum is a chain of 64 dependent additions,
    and two chains keep the core busy where one leaves it waiting. Returns six floats."""
    n = frame[0]
    m1, m2 = u.shape[1], u.shape[2]
    s1 = m2 * POINT_WIDTH
    s0 = m1 * s1
    oi = _stencil_offsets(x0, inv_dx, n, frame[1], u.shape[0], s0)
    oj = _stencil_offsets(x1, inv_dx, n, frame[2], m1, s1)
    ok = _stencil_offsets(x2, inv_dx, n, frame[3], m2, POINT_WIDTH)
    pi = _stencil_offsets(y0, inv_dx, n, frame[1], u.shape[0], s0)
    pj = _stencil_offsets(y1, inv_dx, n, frame[2], m1, s1)
    pk = _stencil_offsets(y2, inv_dx, n, frame[3], m2, POINT_WIDTH)
    wx = _stencil_weights(x0, inv_dx, n)
    wy = _stencil_weights(x1, inv_dx, n)
    wz = _stencil_weights(x2, inv_dx, n)
    vx = _stencil_weights(y0, inv_dx, n)
    vy = _stencil_weights(y1, inv_dx, n)
    vz = _stencil_weights(y2, inv_dx, n)
    r0 = r1 = r2 = q0 = q1 = q2 = 0.0
    r0, r1, r2, q0, q1, q2 = _tricubic_plane_pair(u, oi[0], oj, ok, wx[0], wy, wz, r0, r1, r2,
                                                  pi[0], pj, pk, vx[0], vy, vz, q0, q1, q2)
    r0, r1, r2, q0, q1, q2 = _tricubic_plane_pair(u, oi[1], oj, ok, wx[1], wy, wz, r0, r1, r2,
                                                  pi[1], pj, pk, vx[1], vy, vz, q0, q1, q2)
    r0, r1, r2, q0, q1, q2 = _tricubic_plane_pair(u, oi[2], oj, ok, wx[2], wy, wz, r0, r1, r2,
                                                  pi[2], pj, pk, vx[2], vy, vz, q0, q1, q2)
    r0, r1, r2, q0, q1, q2 = _tricubic_plane_pair(u, oi[3], oj, ok, wx[3], wy, wz, r0, r1, r2,
                                                  pi[3], pj, pk, vx[3], vy, vz, q0, q1, q2)
    return r0, r1, r2, q0, q1, q2


@njit(**_INL)
def interpolate_one(u, frame, x0, x1, x2, inv_dx, interpolation):
    if interpolation == TRICUBIC:
        return tricubic(u, x0, x1, x2, inv_dx, frame)
    return trilinear(u, x0, x1, x2, inv_dx, frame)


@njit(**_INL)
def interpolate_span(u, frame, x, lo, hi, inv_dx, interpolation, out, offset):
    """``out[:, p - offset] = u(x[:, p])`` for the particles ``lo <= p < hi``; tricubic two at a time
    (:func:`tricubic_pair`, the same values as one at a time)."""
    p = lo
    if interpolation == TRICUBIC:
        while p + 1 < hi:
            r = tricubic_pair(u, x[0, p], x[1, p], x[2, p], x[0, p + 1], x[1, p + 1], x[2, p + 1], inv_dx, frame)
            out[0, p - offset] = r[0]
            out[1, p - offset] = r[1]
            out[2, p - offset] = r[2]
            out[0, p + 1 - offset] = r[3]
            out[1, p + 1 - offset] = r[4]
            out[2, p + 1 - offset] = r[5]
            p += 2
    while p < hi:
        r0, r1, r2 = interpolate_one(u, frame, x[0, p], x[1, p], x[2, p], inv_dx, interpolation)
        out[0, p - offset] = r0
        out[1, p - offset] = r1
        out[2, p - offset] = r2
        p += 1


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
    npart = x.shape[1]
    for ch in prange((npart + CHUNK - 1) // CHUNK):
        interpolate_span(u, frame, x, ch * CHUNK, min((ch + 1) * CHUNK, npart), inv_dx, interpolation, out, 0)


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
def _push_start(x0, x1, x2, v0, v1, v2, f0, f1, f2, length, inv_tau_stokes, re_coef, dt, law, integrator, g0, g1, g2):
    """A sub-step of one particle up to its interpolation at the new position (see :func:`advance`):
    returns ``(x', v, c)``, seven floats. Verlet: ``v`` as given and ``c = dt / (2 tau_p)`` for
    :func:`_push_end`; exponential: ``v = v'``, final, and ``c = 0``."""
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
        return (_periodic(x0 + a0 * dt - w0 * g, length), _periodic(x1 + a1 * dt - w1 * g, length),
                _periodic(x2 + a2 * dt - w2 * g, length), a0 - w0 * e, a1 - w1 * e, a2 - w2 * e, 0.0)
    c = 0.5 * dt * inv_tau
    h = c * dt
    q = 0.5 * dt * dt
    return (_periodic(x0 + v0 * dt + h * w0 + q * g0, length), _periodic(x1 + v1 * dt + h * w1 + q * g1, length),
            _periodic(x2 + v2 * dt + h * w2 + q * g2, length), v0, v1, v2, c)


@njit(**_INL)
def _push_end(v0, v1, v2, f0, f1, f2, n0, n1, n2, c, dt, integrator, g0, g1, g2):
    """The new velocity once the fluid velocity ``n`` at the new position is known: Verlet
    ``v' = (v + c (u_f - v + n) + g' dt) / (1 + c)`` (``v``, ``u_f = f`` at the sub-step's start);
    exponential, ``v`` (already final, :func:`_push_start`)."""
    if integrator == EXPONENTIAL:
        return v0, v1, v2
    den = 1.0 / (1.0 + c)
    return ((v0 + c * ((f0 - v0) + n0) + g0 * dt) * den, (v1 + c * ((f1 - v1) + n1) + g1 * dt) * den,
            (v2 + c * ((f2 - v2) + n2) + g2 * dt) * den)


@njit(**_INL)
def push_one(x0, x1, x2, v0, v1, v2, f0, f1, f2, u, frame, inv_dx, length, inv_tau_stokes, re_coef, dt, interpolation, law,
             integrator, g0, g1, g2):
    """One sub-step of one particle (see :func:`advance`): returns ``(x', v', u_f(x'))`` as nine floats.
    ``(g0, g1, g2)`` [m/s^2]: the body acceleration (gravity less buoyancy), constant over the sub-step."""
    y0, y1, y2, s0, s1, s2, c = _push_start(x0, x1, x2, v0, v1, v2, f0, f1, f2, length, inv_tau_stokes, re_coef, dt,
                                            law, integrator, g0, g1, g2)
    n0, n1, n2 = interpolate_one(u, frame, y0, y1, y2, inv_dx, interpolation)
    s0, s1, s2 = _push_end(s0, s1, s2, f0, f1, f2, n0, n1, n2, c, dt, integrator, g0, g1, g2)
    return y0, y1, y2, s0, s1, s2, n0, n1, n2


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
#: doubles is 18 KB) while the innermost loops run over independent particles (:func:`push_chunk`)
CHUNK = 256


@njit(**_INL)
def push_chunk(x, v, uf, u, frame, inv_dx, length, inv_tau_stokes, re_coef, dt, interpolation, law, integrator, g0,
               g1, g2, impulse, lo, hi, scratch):
    """One sub-step of the particles ``lo <= p < hi`` (arrays and arguments as :func:`advance`), each as
    :func:`push_one`, in three passes: the drag and the new positions (:func:`_push_start`), the fluid
    velocity there (:func:`interpolate_span`, into ``scratch[0:3]``), the new velocities
    (:func:`_push_end`). ``scratch`` (4, ``CHUNK``) holds the new ``u_f`` and ``c`` between the passes."""
    for p in range(lo, hi):
        y0, y1, y2, s0, s1, s2, c = _push_start(x[0, p], x[1, p], x[2, p], v[0, p], v[1, p], v[2, p], uf[0, p],
                                                uf[1, p], uf[2, p], length, inv_tau_stokes[p], re_coef[p], dt, law,
                                                integrator, g0, g1, g2)
        x[0, p] = y0
        x[1, p] = y1
        x[2, p] = y2
        if integrator == EXPONENTIAL:
            add_impulse(impulse, p, s0 - v[0, p], s1 - v[1, p], s2 - v[2, p], g0, g1, g2, dt)
            v[0, p] = s0
            v[1, p] = s1
            v[2, p] = s2
        scratch[3, p - lo] = c
    interpolate_span(u, frame, x, lo, hi, inv_dx, interpolation, scratch, lo)
    for p in range(lo, hi):
        n0, n1, n2 = scratch[0, p - lo], scratch[1, p - lo], scratch[2, p - lo]
        if integrator != EXPONENTIAL:
            s0, s1, s2 = _push_end(v[0, p], v[1, p], v[2, p], uf[0, p], uf[1, p], uf[2, p], n0, n1, n2,
                                   scratch[3, p - lo], dt, integrator, g0, g1, g2)
            add_impulse(impulse, p, s0 - v[0, p], s1 - v[1, p], s2 - v[2, p], g0, g1, g2, dt)
            v[0, p] = s0
            v[1, p] = s1
            v[2, p] = s2
        uf[0, p] = n0
        uf[1, p] = n1
        uf[2, p] = n2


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
    minus its mass times that). Chunks of :data:`CHUNK` particles are advanced
    through all their sub-steps in turn (:func:`push_chunk`).
    """
    npart = x.shape[1]
    nchunks = (npart + CHUNK - 1) // CHUNK
    g0, g1, g2 = gravity[0], gravity[1], gravity[2]
    for ch in prange(nchunks):
        lo = ch * CHUNK
        hi = min(lo + CHUNK, npart)
        work = np.empty((4, CHUNK))  # 8 KB per chunk, not per sub-step (a per-thread array would not cache)
        for _ in range(substeps):
            push_chunk(x, v, uf, u, frame, inv_dx, length, inv_tau_stokes, re_coef, dt, interpolation, law,
                       integrator, g0, g1, g2, impulse, lo, hi, work)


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
