"""Stochastic one-particle collision models: SOP and CSOP with the LFA or GFA frequency (paper Sect. 2.5, 3).

In every particle sub-step of ``dt`` each real particle, after its push, may
collide with a fictitious partner that is generated for it and then
discarded:

1. partner velocity ``v2 = a v1 + b' u_f + c' xi`` (:mod:`.partner`: SOP Eq. 15,
   CSOP Eq. 30), ``xi`` three standard normals;
2. acceptance with probability ``P = 1 - exp(-f_c dt)`` (Eq. 46), ``f_c`` from
   the LFA (Eq. 36: ``g0 pi d^2 n_p(x1) |v1 - v2|``, partner generated for
   every particle; :func:`advance_lfa`) or the GFA (Eq. 45: one ``f_c`` for
   the cloud, partner generated only for accepted collisions;
   :func:`advance_gfa`) (:mod:`.frequency`);
3. impact point uniform on the cross-section and collision normal ``k`` on the
   approaching side (Eqs. 31–35, :func:`.partner.impact_normal`);
4. the hard-sphere update of the real particle only, equal masses:
   ``v1' = v1 - (1 + e_c)/2 (w.k) k`` (Eq. 11 with the sign trap fixed).

A polydisperse cloud draws the partner's size class first (GFA: by the pair
frequencies; LFA: by cross-section times the class's number density), its
velocity from that class's statistics, and updates with the partner's mass,
``(1 + e_c) m_k / (m_i + m_k)`` instead of ``(1 + e_c)/2``
(:func:`_gfa_collision_classes`, :func:`_lfa_collision_classes`;
``docs/polydisperse.md``).

Random numbers are Philox4x32-10 keyed by ``(seed, stream)`` and counted by
``(particle id, step, sub-step, draw)`` (:mod:`stocoll.philox`): results do not
depend on the thread count, the memory order or the checkpoint.

Each particle is independent of the others, so push and collision run in one
fused pass over chunks of particles (as :func:`stocoll.particles.kernels.advance`),
with the sub-steps of a fluid step inside it; the LFA's local ``n_p`` is
counted once per fluid step and frozen over its sub-steps, like the fluid
velocity. The same pass writes the collision records (pre-collision ``v1``,
``v2``, ``k``, ``u_f``) into per-chunk slots and the cloud's moments
``<v.v>, <u_f.u_f>, <v.u_f>, <1/tau_p>`` into per-chunk sums (summed in a fixed
order: thread-count independent) for the on-line estimates.
"""

from __future__ import annotations

import logging
import math
import zlib

import numpy as np
from numba import njit, prange

from ..parallel import SerialComm
from ..particles.kernels import CHUNK, _local, drag_factor, push_chunk, whole_frame
from ..particles.moments import class_moments, cloud_moments
from ..particles.motion import volume_fraction
from ..philox import NORMAL_BOUND, ZIG_F, ZIG_K, ZIG_W, counter, first_uniforms, normal, philox4x32, uniform
from .correlation import RPP_MODELS
from .estimates import CellStatistics, ModelStatistics
from .frequency import (
    FREQUENCY_ALGORITHMS,
    block_number_density,
    collision_probability,
    contact_values,
    gfa_frequency,
    pair_frequency,
    radial_distribution,
)
from .model import COLLISION_MODELS, CollisionModel, CollisionRecords
from .partner import PARTNER_MODELS, CovarianceError, cross_class_coefficients, impact_normal
from .settings import StochasticConfig

log = logging.getLogger("stocoll")

#: fields of a collision record, in order: pre-collision v1 (3), partner v2 (3), normal k (3), u_f seen (3), and
#: the size classes of the real particle and of its partner
RECORD_FIELDS = 14
#: columns of the per-class-pair table ``pairs[i, k]`` (real particle of class ``i``, partner of class ``k``):
#: partner coefficients ``(a, b', c')``, the update factor ``(1 + e_c) m_k / (m_i + m_k)``, then for the GFA the
#: cumulative probability of partner class ``k`` given a collision, for the LFA ``g_ik pi d_ik^2 dt`` [m^3] and
#: the global partner number density [1/m^3]
PAIR_COLUMNS = 6
_TWO_PI = 2.0 * math.pi
#: the largest ``|xi|`` of three normals of :func:`stocoll.philox.normal`
_XI_BOUND = math.sqrt(3.0) * NORMAL_BOUND
#: the word of a particle's first Philox block of a sub-step that is its acceptance draw: the LFA's (its
#: other three are the partner's normals) and the GFA's (the next two are the impact point)
LFA_WORD = 3
GFA_WORD = 0

#: the LFA kernel's ``rate`` and ``state_coefs`` of a model whose partner is conditioned on ``u_f``
NO_RATE = np.zeros((3, 0))
NO_STATE_COEFFICIENTS = np.zeros(2)

STOCHASTIC_VARIABLES: dict[str, tuple[str, str]] = {
    "model_r_fp": ("1", "R_fp fed to the collision model (on-line estimate or given)"),
    "model_r_pp": ("1", "R_pp fed to the collision model (from its R_pp model)"),
    "model_st_t": ("1", "St_t fed to the R_pp model: tau_fp^F / T_L, T_L as stochastic.lagrangian_time says "
                   "(default: the Eulerian integral time T_E)"),
    "model_q_p2": ("m^2/s^2", "q_p^2 fed to the collision model"),
    "model_frequency_gfa": ("1/s", "Eq. 45 frequency with the model inputs (the GFA's f_c)"),
    "collisions_unrecorded": ("1", "collisions counted but not recorded for the PDFs (record buffer full)"),
}


# --------------------------------------------------------------------------- kernels
@njit(cache=True, inline="always")
def _partner(v0, v1, v2, f0, f1, f2, a, b, c, r, c0, c1, c2, c3, k0, k1, kn, wn, fn):
    """Partner velocity ``a v + b u_f + c xi`` (Eqs. 15, 30) with ``xi`` from the words ``r[0:3]``."""
    z0 = normal(r[0], kn, wn, fn, c0, c1, c2, c3 + np.uint64(64), k0, k1)
    z1 = normal(r[1], kn, wn, fn, c0, c1, c2, c3 + np.uint64(80), k0, k1)
    z2 = normal(r[2], kn, wn, fn, c0, c1, c2, c3 + np.uint64(96), k0, k1)
    return a * v0 + b * f0 + c * z0, a * v1 + b * f1 + c * z1, a * v2 + b * f2 + c * z2


@njit(cache=True, parallel=True, nogil=True)
def partner_velocities(v, uf, ids, a, b, c, k0, k1, step, kn, wn, fn):
    """Partner velocities (3, n) for real particles ``v`` seeing ``uf`` (3, n), drawn as the LFA draws them."""
    out = np.empty_like(v)
    k0 = np.uint64(k0)
    k1 = np.uint64(k1)
    for p in prange(v.shape[1]):
        c0, c1, c2, c3 = counter(ids[p], step, 0, 0)
        r = philox4x32(c0, c1, c2, c3, k0, k1)
        out[0, p], out[1, p], out[2, p] = _partner(v[0, p], v[1, p], v[2, p], uf[0, p], uf[1, p], uf[2, p], a, b,
                                                   c, r, c0, c1, c2, c3, k0, k1, kn, wn, fn)
    return out


@njit(cache=True, inline="always")
def _relative_velocity(v0, v1, v2, p0, p1, p2):
    """``w = v - v_partner`` and ``|w|`` of a real particle and its partner."""
    w0 = v0 - p0
    w1 = v1 - p1
    w2 = v2 - p2
    return w0, w1, w2, math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)


@njit(cache=True, inline="always")
def _estimate_cell(x0, x1, x2, est_side, length):
    """Index of the estimate cell holding ``x`` (0 for the cloud's global estimates)."""
    if est_side > 1:
        inv_e = est_side / length
        return ((min(int(x0 * inv_e), est_side - 1) * est_side + min(int(x1 * inv_e), est_side - 1)) * est_side
                + min(int(x2 * inv_e), est_side - 1))
    return 0


@njit(cache=True, inline="always")
def _collide(v0, v1, v2, p0, p1, p2, f0, f1, f2, w0, w1, w2, wabs, beta, alpha, half, records, o, record):
    """Hard-sphere update of the real particle only (Eq. 11, equal masses): ``v1' = v1 - (1 + e_c)/2 (w.k) k``,
    ``k`` from the impact point ``(beta, alpha)`` (Eqs. 31–35); writes the record at column ``o`` if ``record``."""
    inv = 1.0 / wabs
    kx, ky, kz = impact_normal(w0 * inv, w1 * inv, w2 * inv, beta, alpha)
    if record:
        records[0, o] = v0
        records[1, o] = v1
        records[2, o] = v2
        records[3, o] = p0
        records[4, o] = p1
        records[5, o] = p2
        records[6, o] = kx
        records[7, o] = ky
        records[8, o] = kz
        records[9, o] = f0
        records[10, o] = f1
        records[11, o] = f2
    g = half * (w0 * kx + w1 * ky + w2 * kz)  # w.k = |w| sqrt(1 - beta) > 0: approaching
    return v0 - g * kx, v1 - g * ky, v2 - g * kz


@njit(cache=True, inline="always")
def _store(x, v, uf, p, x0, x1, x2, v0, v1, v2, f0, f1, f2):
    """Particle ``p``'s new position, velocity and fluid velocity seen."""
    x[0, p] = x0
    x[1, p] = x1
    x[2, p] = x2
    v[0, p] = v0
    v[1, p] = v1
    v[2, p] = v2
    uf[0, p] = f0
    uf[1, p] = f1
    uf[2, p] = f2


@njit(cache=True, inline="always")
def _chunk_sums(v, uf, re_coef, inv_tau_stokes, law, lo, hi, size_class, sums, ch):
    """Chunk sums of ``v.v, u_f.u_f, v.u_f, 1/tau_p`` for the on-line estimates, ``sums[ch, class]`` per size
    class (one class: ``sums[ch, 0]``)."""
    if sums.shape[1] > 1:
        _class_sums(v, uf, re_coef, inv_tau_stokes, law, lo, hi, size_class, sums, ch)
        return
    svv = 0.0
    sff = 0.0
    svf = 0.0
    sit = 0.0
    for p in range(lo, hi):
        a0 = v[0, p]
        a1 = v[1, p]
        a2 = v[2, p]
        b0 = uf[0, p]
        b1 = uf[1, p]
        b2 = uf[2, p]
        svv += a0 * a0 + a1 * a1 + a2 * a2
        sff += b0 * b0 + b1 * b1 + b2 * b2
        svf += a0 * b0 + a1 * b1 + a2 * b2
        d0 = b0 - a0
        d1 = b1 - a1
        d2 = b2 - a2
        sit += drag_factor(re_coef[p] * math.sqrt(d0 * d0 + d1 * d1 + d2 * d2), law) * inv_tau_stokes[p]
    sums[ch, 0, 0] = svv
    sums[ch, 0, 1] = sff
    sums[ch, 0, 2] = svf
    sums[ch, 0, 3] = sit


@njit(cache=True, inline="always")
def _class_sums(v, uf, re_coef, inv_tau_stokes, law, lo, hi, size_class, sums, ch):
    """:func:`_chunk_sums` per size class."""
    sums[ch, :, :] = 0.0
    for p in range(lo, hi):
        c = size_class[p]
        a0 = v[0, p]
        a1 = v[1, p]
        a2 = v[2, p]
        b0 = uf[0, p]
        b1 = uf[1, p]
        b2 = uf[2, p]
        sums[ch, c, 0] += a0 * a0 + a1 * a1 + a2 * a2
        sums[ch, c, 1] += b0 * b0 + b1 * b1 + b2 * b2
        sums[ch, c, 2] += a0 * b0 + a1 * b1 + a2 * b2
        d0 = b0 - a0
        d1 = b1 - a1
        d2 = b2 - a2
        sums[ch, c, 3] += drag_factor(re_coef[p] * math.sqrt(d0 * d0 + d1 * d1 + d2 * d2), law) * inv_tau_stokes[p]


@njit(cache=True, inline="always")
def _pick_class(cumulative, u):
    """The first class ``k`` with ``u < cumulative[k]`` (the last when round-off leaves ``u`` above them all)."""
    last = cumulative.shape[0] - 1
    for k in range(last):
        if u < cumulative[k]:
            return k
    return last


@njit(cache=True, inline="always")
def _collide_classes(v0, v1, v2, p0, p1, p2, f0, f1, f2, w0, w1, w2, wabs, beta, alpha, pairs, ci, ck, records, o,
                     record):
    """:func:`_collide` with a partner of class ``ck`` (its mass in ``pairs[ci, ck, 3]``); the record also holds
    both classes."""
    out = _collide(v0, v1, v2, p0, p1, p2, f0, f1, f2, w0, w1, w2, wabs, beta, alpha, pairs[ci, ck, 3], records, o,
                   record)
    if record:
        records[12, o] = ci
        records[13, o] = ck
    return out


@njit(cache=True, inline="always")
def _count_cell(x0, x1, x2, inv_dx, n, counts, count_frame):
    """Indices into the block counts ``counts`` (K, m0, m1, m2) of the grid cell holding ``x``."""
    return (_local(min(int(x0 * inv_dx), n - 1), count_frame[1], counts.shape[1], n),
            _local(min(int(x1 * inv_dx), n - 1), count_frame[2], counts.shape[2], n),
            _local(min(int(x2 * inv_dx), n - 1), count_frame[3], counts.shape[3], n))


@njit(cache=True, inline="always")
def _gfa_collision(x0, x1, x2, v0, v1, v2, f0, f1, f2, draw, pid, step, s, coefs, est_side, length, half, k0, k1,
                   kn, wn, fn, records, o, record):
    """One GFA try of one particle after its push in sub-step ``s``: accepted if the uniform ``draw`` (word 0
    of its first block, :data:`GFA_WORD`) is below ``P = coefs[e, 3]`` (Eq. 46 with Eq. 45), then partner
    (Eqs. 15/30), impact point and update. Returns the new velocity and whether it collided."""
    e = _estimate_cell(x0, x1, x2, est_side, length)
    if draw < coefs[e, 3]:  # the block again, and the partner, only for accepted collisions
        c0, c1, c2, c3 = counter(pid, step, s, 0)
        r = philox4x32(c0, c1, c2, c3, k0, k1)
        beta = uniform(r[1])
        alpha = _TWO_PI * uniform(r[2])
        q = philox4x32(c0, c1, c2, c3 + np.uint64(1), k0, k1)
        p0, p1, p2 = _partner(v0, v1, v2, f0, f1, f2, coefs[e, 0], coefs[e, 1], coefs[e, 2], q, c0, c1, c2, c3, k0,
                              k1, kn, wn, fn)
        w0, w1, w2, wabs = _relative_velocity(v0, v1, v2, p0, p1, p2)
        if wabs > 0.0:
            v0, v1, v2 = _collide(v0, v1, v2, p0, p1, p2, f0, f1, f2, w0, w1, w2, wabs, beta, alpha, half, records,
                                  o, record)
            return v0, v1, v2, True
    return v0, v1, v2, False


@njit(cache=True, inline="always")
def _gfa_collision_classes(x0, x1, x2, v0, v1, v2, f0, f1, f2, draw, pid, step, s, ci, pairs, class_p, k0, k1, kn,
                           wn, fn, records, o, record):
    """:func:`_gfa_collision` for a particle of size class ``ci`` of a polydisperse cloud: accepted if the
    uniform ``draw`` (as there) is below ``class_p[ci] = 1 - exp(-sum_k f_ik dt)``, the partner's class ``k``
    drawn with probability ``f_ik / sum_k f_ik`` (``pairs[ci, :, 4]`` cumulative), then its velocity with the
    pair's coefficients and the update with its mass (``pairs[ci, k, 3]``). Returns the new velocity and
    whether it collided."""
    if draw < class_p[ci]:
        c0, c1, c2, c3 = counter(pid, step, s, 0)
        r = philox4x32(c0, c1, c2, c3, k0, k1)
        beta = uniform(r[1])
        alpha = _TWO_PI * uniform(r[2])
        q = philox4x32(c0, c1, c2, c3 + np.uint64(1), k0, k1)
        ck = _pick_class(pairs[ci, :, 4], uniform(q[3]))
        p0, p1, p2 = _partner(v0, v1, v2, f0, f1, f2, pairs[ci, ck, 0], pairs[ci, ck, 1], pairs[ci, ck, 2], q, c0,
                              c1, c2, c3, k0, k1, kn, wn, fn)
        w0, w1, w2, wabs = _relative_velocity(v0, v1, v2, p0, p1, p2)
        if wabs > 0.0:
            v0, v1, v2 = _collide_classes(v0, v1, v2, p0, p1, p2, f0, f1, f2, w0, w1, w2, wabs, beta, alpha, pairs, ci,
                                          ck, records, o, record)
            return v0, v1, v2, True
    return v0, v1, v2, False


@njit(cache=True, inline="always")
def _lfa_collision_classes(x0, x1, x2, v0, v1, v2, f0, f1, f2, pid, step, s, ci, pairs, k0, k1, kn, wn, fn, records,
                           o, record, inv_dx, n, density, counts, count_frame, local):
    """:func:`_lfa_collision` for a particle of size class ``ci`` of a polydisperse cloud: the partner's class
    ``k`` drawn with probability ``g_ik d_ik^2 n_k / sum_j g_ij d_ij^2 n_j`` (``n_k`` the local number density
    of class ``k``, from ``counts[k]``, without the particle itself, or the global one ``pairs[ci, k, 5]``),
    its velocity with the pair's coefficients, accepted with ``1 - exp(-sum_j g_ij pi d_ij^2 n_j |w| dt)``, and
    the update with its mass. Returns the new velocity and whether it collided."""
    weight, inv_block_volume = density[2], density[3]
    classes = pairs.shape[1]
    c0, c1, c2, c3 = counter(pid, step, s, 0)
    i, j, k = _count_cell(x0, x1, x2, inv_dx, n, counts, count_frame) if local else (0, 0, 0)
    total = 0.0
    for c in range(classes):
        total += pairs[ci, c, 4] * _partners_near(c, ci, pairs, weight, inv_block_volume, counts, i, j, k, local)
    if total <= 0.0:
        return v0, v1, v2, False
    z = philox4x32(c0, c1, c2, c3 + np.uint64(2), k0, k1)
    target = uniform(z[0]) * total
    ck = classes - 1
    run = 0.0
    for c in range(classes - 1):
        run += pairs[ci, c, 4] * _partners_near(c, ci, pairs, weight, inv_block_volume, counts, i, j, k, local)
        if target < run:
            ck = c
            break
    r = philox4x32(c0, c1, c2, c3, k0, k1)
    p0, p1, p2 = _partner(v0, v1, v2, f0, f1, f2, pairs[ci, ck, 0], pairs[ci, ck, 1], pairs[ci, ck, 2], r, c0, c1,
                          c2, c3, k0, k1, kn, wn, fn)
    w0, w1, w2, wabs = _relative_velocity(v0, v1, v2, p0, p1, p2)
    if uniform(r[3]) < -math.expm1(-total * wabs) and wabs > 0.0:
        q = philox4x32(c0, c1, c2, c3 + np.uint64(1), k0, k1)
        beta = uniform(q[0])
        alpha = _TWO_PI * uniform(q[1])
        v0, v1, v2 = _collide_classes(v0, v1, v2, p0, p1, p2, f0, f1, f2, w0, w1, w2, wabs, beta, alpha, pairs, ci,
                                      ck, records, o, record)
        return v0, v1, v2, True
    return v0, v1, v2, False


@njit(cache=True, inline="always")
def _partners_near(c, ci, pairs, weight, inv_block_volume, counts, i, j, k, local):
    """Number density [1/m^3] of the partners of class ``c`` around a particle of class ``ci``: local (the 3x3x3
    block count of class ``c`` without the particle itself) or global (``pairs[ci, c, 5]``)."""
    if not local:
        return pairs[ci, c, 5]
    return block_number_density(weight, counts[c, i, j, k], 1.0 if c == ci else 0.0, inv_block_volume)


@njit(cache=True, inline="always")
def _lfa_threshold(x0, x1, x2, v0, v1, v2, given, coefs, est_side, length, density, inv_dx, n, counts, count_frame,
                   local):
    """The LFA's bound for one particle after its push: its estimate cell ``e``, its probability of collision
    per unit ``|w|``, ``per_speed = g0 pi d^2 dt n_p`` [s/m], and ``per_speed`` times
    ``|(1 - a) v - b' m| + |c'| sqrt(3) z_max``
    (:data:`~stocoll.philox.NORMAL_BOUND`), a bound on its probability of collision
    ``1 - exp(-g0 pi d^2 dt n_p |w|)`` whatever its partner's normals (``1 - exp(-x) <= x``).
    ``n_p`` local (``counts`` of the 3x3x3 block of grid cells around the particle's, ``n`` cells per side,
    held as ``count_frame`` says) or global; ``density`` and ``given`` as :func:`_lfa_collision` says."""
    lfa_rate, number_density, weight, inv_block_volume = density[0], density[1], density[2], density[3]
    m0, m1, m2 = given
    e = _estimate_cell(x0, x1, x2, est_side, length)
    npl = number_density
    if local:
        i, j, k = _count_cell(x0, x1, x2, inv_dx, n, counts, count_frame)
        npl = block_number_density(weight, counts[0, i, j, k], 1.0, inv_block_volume)
    a = coefs[e, 0]
    b = coefs[e, 1]
    c = coefs[e, 2]
    d0 = (1.0 - a) * v0 - b * m0
    d1 = (1.0 - a) * v1 - b * m1
    d2 = (1.0 - a) * v2 - b * m2
    # the last term covers the round-off of w = v - (a v + b' m + c' xi) against d - c' xi
    bound = (math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) + abs(c) * _XI_BOUND
             + 1e-9 * (abs(v0) + abs(v1) + abs(v2) + abs(b) * (abs(m0) + abs(m1) + abs(m2))))
    per_speed = lfa_rate * npl
    return e, per_speed, per_speed * bound


@njit(cache=True, inline="always")
def _lfa_collision(x0, x1, x2, v0, v1, v2, f0, f1, f2, given, draw, pid, step, s, coefs, est_side, length, half, k0,
                   k1, zig, records, o, record, inv_dx, n, density, counts, count_frame, local):
    """One LFA try of one particle after its push in sub-step ``s``: partner ``a v + b' m + c' xi`` (``m =
    given``, three floats: the fluid velocity seen ``f`` for SOP and CSOP, Eqs. 15, 30; ``zig`` the ziggurat's
    tables), accepted with ``1 - exp(-g0 pi d^2 dt n_p |w|)`` (Eqs. 36, 46), ``n_p`` as
    :func:`_lfa_threshold` says; ``density`` as :func:`advance_lfa` says.

    The acceptance ``draw`` (word 3 of the particle's first block, :data:`LFA_WORD`) comes first: a draw
    at or above the bound of :func:`_lfa_threshold` rejects whatever the normals would be, and neither
    they nor the rest of the block are drawn: the same collisions, to the last bit, as drawing the
    partner for every particle. Returns the new velocity and whether it collided."""
    m0, m1, m2 = given
    kn, wn, fn = zig
    e, per_speed, threshold = _lfa_threshold(x0, x1, x2, v0, v1, v2, given, coefs, est_side, length, density, inv_dx, n,
                                        counts, count_frame, local)
    if draw >= threshold:
        return v0, v1, v2, False
    c0, c1, c2, c3 = counter(pid, step, s, 0)
    r = philox4x32(c0, c1, c2, c3, k0, k1)
    p0, p1, p2 = _partner(v0, v1, v2, m0, m1, m2, coefs[e, 0], coefs[e, 1], coefs[e, 2], r, c0, c1, c2, c3, k0, k1,
                          kn, wn, fn)
    w0, w1, w2, wabs = _relative_velocity(v0, v1, v2, p0, p1, p2)
    if draw < -math.expm1(-per_speed * wabs) and wabs > 0.0:
        q = philox4x32(c0, c1, c2, c3 + np.uint64(1), k0, k1)
        beta = uniform(q[0])
        alpha = _TWO_PI * uniform(q[1])
        v0, v1, v2 = _collide(v0, v1, v2, p0, p1, p2, f0, f1, f2, w0, w1, w2, wabs, beta, alpha, half, records, o,
                              record)
        return v0, v1, v2, True
    return v0, v1, v2, False


@njit(cache=True, inline="always")
def _given(f0, f1, f2, rate, bu, ba, p, rated):
    """What the partner is conditioned on: ``u_f``, or the fluid's state ``B_u u_f + B_a rate[:, p]``."""
    if rated:
        return bu * f0 + ba * rate[0, p], bu * f1 + ba * rate[1, p], bu * f2 + ba * rate[2, p]
    return f0, f1, f2


@njit(cache=True, inline="always")
def _kept(v, p, v0, v1, v2, hit, m):
    """After a particle's collision try: on a hit, its new velocity ``v[:, p] = (v0, v1, v2)`` and ``m + 1``
    collisions of the chunk so far; otherwise ``m``."""
    if hit:
        v[0, p] = v0
        v[1, p] = v1
        v[2, p] = v2
        return m + 1
    return m


@njit(cache=True, inline="always")
def _lfa_chunk(x, v, uf, ids, rate, rated, bu, ba, lo, hi, work, step, s, coefs, est_side, length, half, k0, k1,
               zig, records, base, m, capacity, inv_dx, n, density, counts, count_frame, local):
    """The LFA tries of the particles ``[lo, hi)`` of one chunk, pushed in sub-step ``s`` (``v`` updated in
    place), in three passes: their acceptance draws (:func:`~stocoll.philox.first_uniforms`, into
    ``work[0]``), their bounds (:func:`_lfa_threshold`, into ``work[1]``), both loops without the rare
    collision's code, so they run tight; then :func:`_lfa_collision` for the few whose draw is below
    their bound, in particle order. ``m`` collisions of the chunk so far, recorded from ``base``;
    returns their number after.

    The second pass takes the largest ``n_p`` of the counts (``density[4]``) for every particle, so it
    reads no counts; :func:`_lfa_collision` then tries each particle against its own ``n_p``. Products of
    positive numbers round monotonically, so the screen is never below a particle's own bound: the same
    particles reach their own bound, and collide, as with the own bound in the second pass."""
    first_uniforms(ids, step, s, LFA_WORD, k0, k1, lo, hi, work, 0)
    screen = (density[0], density[4], density[2], density[3], density[4])
    for p in range(lo, hi):
        f0, f1, f2 = uf[0, p], uf[1, p], uf[2, p]
        work[1, p - lo] = _lfa_threshold(x[0, p], x[1, p], x[2, p], v[0, p], v[1, p], v[2, p],
                                         _given(f0, f1, f2, rate, bu, ba, p, rated), coefs, est_side, length,
                                         screen, inv_dx, n, counts, count_frame, False)[2]
    for p in range(lo, hi):
        if work[0, p - lo] >= work[1, p - lo]:
            continue
        f0, f1, f2 = uf[0, p], uf[1, p], uf[2, p]
        v0, v1, v2, hit = _lfa_collision(x[0, p], x[1, p], x[2, p], v[0, p], v[1, p], v[2, p], f0, f1, f2,
                                         _given(f0, f1, f2, rate, bu, ba, p, rated), work[0, p - lo], ids[p],
                                         step, s, coefs, est_side, length, half, k0, k1, zig, records, base + m,
                                         m < capacity, inv_dx, n, density, counts, count_frame, local)
        m = _kept(v, p, v0, v1, v2, hit, m)
    return m


@njit(cache=True, inline="always")
def _gfa_chunk(x, v, uf, ids, size_class, lo, hi, work, step, s, poly, coefs, est_side, length, half, pairs,
               class_p, k0, k1, zig, records, base, m, capacity):
    """The GFA collisions of the pushed particles ``lo <= p < hi`` in sub-step ``s`` of ``step``, in particle
    order: the chunk's acceptance draws first (:func:`~stocoll.philox.first_uniforms`, into ``work[0]``),
    then each particle's try (:func:`_gfa_collision`, or :func:`_gfa_collision_classes` when ``poly``).
    ``m`` collisions of the chunk so far, recorded from ``base``; returns their number after."""
    kn, wn, fn = zig
    first_uniforms(ids, step, s, GFA_WORD, k0, k1, lo, hi, work, 0)
    for p in range(lo, hi):
        if poly:
            v0, v1, v2, hit = _gfa_collision_classes(x[0, p], x[1, p], x[2, p], v[0, p], v[1, p], v[2, p],
                                                     uf[0, p], uf[1, p], uf[2, p], work[0, p - lo], ids[p], step,
                                                     s, size_class[p], pairs, class_p, k0, k1, kn, wn, fn,
                                                     records, base + m, m < capacity)
        else:
            v0, v1, v2, hit = _gfa_collision(x[0, p], x[1, p], x[2, p], v[0, p], v[1, p], v[2, p], uf[0, p],
                                             uf[1, p], uf[2, p], work[0, p - lo], ids[p], step, s, coefs, est_side,
                                             length, half, k0, k1, kn, wn, fn, records, base + m, m < capacity)
        m = _kept(v, p, v0, v1, v2, hit, m)
    return m


@njit(cache=True, inline="always")
def _lfa_classes_chunk(x, v, uf, ids, size_class, lo, hi, step, s, pairs, k0, k1, zig, records, base, m, capacity,
                       inv_dx, n, density, counts, count_frame, local):
    """The LFA collisions of a polydisperse cloud's pushed particles ``lo <= p < hi`` in sub-step ``s`` of
    ``step``, in particle order (:func:`_lfa_collision_classes`); ``m`` and the return as
    :func:`_gfa_chunk`."""
    kn, wn, fn = zig
    for p in range(lo, hi):
        v0, v1, v2, hit = _lfa_collision_classes(x[0, p], x[1, p], x[2, p], v[0, p], v[1, p], v[2, p], uf[0, p],
                                                 uf[1, p], uf[2, p], ids[p], step, s, size_class[p], pairs, k0, k1,
                                                 kn, wn, fn, records, base + m, m < capacity, inv_dx, n, density,
                                                 counts, count_frame, local)
        m = _kept(v, p, v0, v1, v2, hit, m)
    return m


@njit(cache=True, parallel=True, nogil=True, fastmath=False)
def advance_gfa(x, v, uf, inv_tau_stokes, re_coef, ids, u, frame, inv_dx, length, dt_sub, substeps, motion, gravity,
                impulse, active, coefs, est_side, size_class, pairs, class_p, restitution, key, step, zig, records,
                record_count, sums, capacity, draws):
    """Push every particle ``substeps`` sub-steps of ``dt_sub`` [s] and, if ``active``, try a GFA collision after
    each push.

    The cloud's arrays ``x, v, uf`` (3, n) and ``inv_tau_stokes, re_coef, ids`` (n,); push as
    :func:`stocoll.particles.kernels.advance` with ``motion = (interpolation, drag law, integrator)``
    codes on the frozen ``u`` (the grid points ``frame`` says, :func:`stocoll.particles.kernels.trilinear`), the body
    acceleration ``gravity`` (3,) and the drag ``impulse`` (3, n) or (3, 0) as there. ``coefs`` (est_side^3, 4): per estimate cell (one for global
    estimates) the partner coefficients ``(a, b', c')`` and ``P = 1 - exp(-f_c dt)`` of Eq. 45;
    ``size_class`` (n,) each particle's size class; with more than one class, ``pairs`` (K, K,
    ``PAIR_COLUMNS``) the class-pair table and ``class_p`` (K,) each class's ``P`` replace ``coefs``
    (:func:`_gfa_collision_classes`); ``restitution`` ``e_c``; Philox ``key = (k0, k1)``, fluid ``step``;
    ziggurat tables ``zig = (kn, wn, fn)``. A uniform draw below ``P`` accepts a collision; only then is
    the partner generated. Outputs (written arrays are arguments, never tuple members: Numba's parallel
    loops do not write through arrays unpacked from a tuple): ``records`` (``RECORD_FIELDS``,
    nchunks * capacity) the first ``capacity`` collisions of each chunk, ``record_count`` (nchunks,) the
    collisions per chunk, and ``sums`` (nchunks, K, 4) the chunk sums of ``v.v, u_f.u_f, v.u_f, 1/tau_p``
    per size class at the end; ``draws`` (nchunks, 2, CHUNK) a work array for each chunk's acceptance draws
    (drawn for the whole chunk before its particles are pushed, :func:`~stocoll.philox.first_uniforms`)
    and, for the LFA, their bounds (:func:`_lfa_chunk`).
    """
    interpolation, law, integrator = motion
    g0, g1, g2 = gravity[0], gravity[1], gravity[2]
    npart = x.shape[1]
    nchunks = (npart + CHUNK - 1) // CHUNK
    half = 0.5 * (1.0 + restitution)
    k0 = np.uint64(key[0])  # keys must stay unsigned: int64 + uint64 would become float64
    k1 = np.uint64(key[1])
    poly = pairs.shape[0] > 1
    for ch in prange(nchunks):
        lo = ch * CHUNK
        hi = min(lo + CHUNK, npart)
        m = 0
        base = ch * capacity
        work = np.empty((4, CHUNK))  # the push's, per chunk (see stocoll.particles.kernels.advance)
        for s in range(substeps):
            push_chunk(x, v, uf, u, frame, inv_dx, length, inv_tau_stokes, re_coef, dt_sub, interpolation, law,
                       integrator, g0, g1, g2, impulse, lo, hi, work)
            if active:  # after the chunk's push: its collisions, each particle's after its own push
                m = _gfa_chunk(x, v, uf, ids, size_class, lo, hi, draws[ch], step, s, poly, coefs, est_side,
                               length, half, pairs, class_p, k0, k1, zig, records, base, m, capacity)
        record_count[ch] = m
        _chunk_sums(v, uf, re_coef, inv_tau_stokes, law, lo, hi, size_class, sums, ch)


@njit(cache=True, parallel=True, nogil=True, fastmath=False)
def advance_lfa(x, v, uf, inv_tau_stokes, re_coef, ids, u, frame, inv_dx, length, dt_sub, substeps, motion, gravity,
                impulse, active, coefs, est_side, size_class, pairs, class_p, restitution, key, step, zig, records,
                record_count, sums, capacity, draws, density, counts, count_frame, rate, state_coefs):
    """Push every particle ``substeps`` sub-steps of ``dt_sub`` [s] and, if ``active``, try an LFA collision after
    each push.

    Arguments as :func:`advance_gfa` (``coefs[:, 3]`` unused); the partner is generated for every
    particle and accepted with ``1 - exp(-g0 pi d^2 dt n_p |w|)`` (Eqs. 36, 46).
    ``density = (g0 pi d^2 dt [m^3], global n_p [1/m^3], weight, 1 / (27 dx^3) [1/m^3], largest n_p
    [1/m^3])`` (the largest: of the counts for the local ``n_p``, the global one otherwise; the screen of
    :func:`_lfa_chunk`); if ``counts``
    (K, m0, m1, m2) is not empty, the local ``n_p = weight (counts[class, cell] - 1) / (27 dx^3)``
    (``weight`` real particles per computational one; ``counts[k]`` the block counts of size class ``k``
    over the cells ``count_frame`` says, whole or a rank's block with its ghost cells,
    :func:`stocoll.collisions.frequency.block_counts`), else the global one. With more than one size class
    the pair table ``pairs`` sets the rates (:func:`_lfa_collision_classes`).
    With ``rate`` (3, n) not empty (one size class), the partner is conditioned on the fluid's state
    ``B_u u_f + B_a rate`` instead of ``u_f`` (``state_coefs = (B_u, B_a)``; ``rate`` the fluid
    acceleration seen, frozen over the step: :mod:`stocoll.collisions.fluid_state`).
    """
    interpolation, law, integrator = motion
    g0, g1, g2 = gravity[0], gravity[1], gravity[2]
    n = frame[0]
    npart = x.shape[1]
    nchunks = (npart + CHUNK - 1) // CHUNK
    half = 0.5 * (1.0 + restitution)
    k0 = np.uint64(key[0])
    k1 = np.uint64(key[1])
    local = counts.shape[1] > 0
    poly = pairs.shape[0] > 1
    rated = rate.shape[1] > 0
    bu = state_coefs[0]
    ba = state_coefs[1]
    for ch in prange(nchunks):
        lo = ch * CHUNK
        hi = min(lo + CHUNK, npart)
        m = 0
        base = ch * capacity
        work = np.empty((4, CHUNK))  # the push's, per chunk (see stocoll.particles.kernels.advance)
        for s in range(substeps):
            push_chunk(x, v, uf, u, frame, inv_dx, length, inv_tau_stokes, re_coef, dt_sub, interpolation, law,
                       integrator, g0, g1, g2, impulse, lo, hi, work)
            if not active:  # after the chunk's push: its collisions, each particle's after its own push
                continue
            if poly:
                m = _lfa_classes_chunk(x, v, uf, ids, size_class, lo, hi, step, s, pairs, k0, k1, zig, records, base,
                                       m, capacity, inv_dx, n, density, counts, count_frame, local)
            else:
                m = _lfa_chunk(x, v, uf, ids, rate, rated, bu, ba, lo, hi, draws[ch], step, s, coefs, est_side,
                               length, half, k0, k1, zig, records, base, m, capacity, inv_dx, n, density, counts,
                               count_frame, local)
        record_count[ch] = m
        _chunk_sums(v, uf, re_coef, inv_tau_stokes, law, lo, hi, size_class, sums, ch)


@njit(cache=True, parallel=True, nogil=True, fastmath=False)
def collide_gfa(x, v, uf, ids, length, coefs, est_side, size_class, pairs, class_p, restitution, key, step, substep,
                zig, records, record_count, capacity, draws):
    """The GFA collisions of one sub-step alone, on particles pushed by the caller (``v`` updated in place);
    draws as :func:`advance_gfa` in sub-step ``substep`` of ``step`` (``draws`` the work array as there).
    Records and counts per chunk of :data:`~stocoll.particles.kernels.CHUNK` particles as there."""
    poly = pairs.shape[0] > 1
    npart = x.shape[1]
    nchunks = (npart + CHUNK - 1) // CHUNK
    half = 0.5 * (1.0 + restitution)
    k0 = np.uint64(key[0])
    k1 = np.uint64(key[1])
    for ch in prange(nchunks):
        lo = ch * CHUNK
        record_count[ch] = _gfa_chunk(x, v, uf, ids, size_class, lo, min(lo + CHUNK, npart), draws[ch], step,
                                      substep, poly, coefs, est_side, length, half, pairs, class_p, k0, k1, zig,
                                      records, ch * capacity, 0, capacity)


@njit(cache=True, parallel=True, nogil=True, fastmath=False)
def collide_lfa(x, v, uf, ids, length, coefs, est_side, size_class, pairs, class_p, restitution, key, step, substep,
                zig, records, record_count, capacity, draws, inv_dx, n, density, counts, count_frame):
    """The LFA collisions of one sub-step alone, on particles pushed by the caller (``v`` updated in place);
    as :func:`collide_gfa`, with ``inv_dx``, ``n`` cells per side, ``density``, ``counts`` and
    ``count_frame`` as :func:`advance_lfa` takes them."""
    npart = x.shape[1]
    nchunks = (npart + CHUNK - 1) // CHUNK
    half = 0.5 * (1.0 + restitution)
    k0 = np.uint64(key[0])
    k1 = np.uint64(key[1])
    local = counts.shape[1] > 0
    poly = pairs.shape[0] > 1
    for ch in prange(nchunks):
        base = ch * capacity
        lo = ch * CHUNK
        hi = min(lo + CHUNK, npart)
        if poly:
            m = _lfa_classes_chunk(x, v, uf, ids, size_class, lo, hi, step, substep, pairs, k0, k1, zig, records,
                                   base, 0, capacity, inv_dx, n, density, counts, count_frame, local)
        else:
            m = _lfa_chunk(x, v, uf, ids, NO_RATE, False, 0.0, 0.0, lo, hi, draws[ch], step, substep, coefs,
                           est_side, length, half, k0, k1, zig, records, base, 0, capacity, inv_dx, n, density,
                           counts, count_frame, local)
        record_count[ch] = m


def stream_key(seed: int, name: str) -> tuple[np.uint64, np.uint64]:
    """Philox key of a cloud's collision stream: its seed (low 32 bits; the high ones folded into the second
    word) and a hash of its name."""
    name_hash = zlib.crc32(f"collisions:{name}".encode())
    return np.uint64(seed & 0xFFFFFFFF), np.uint64((name_hash ^ (seed >> 32)) & 0xFFFFFFFF)


# --------------------------------------------------------------------------- the model
class StochasticCollisions(CollisionModel):
    """A stochastic one-particle collision model of one cloud: inputs, estimates, kernel call and records.

    Subclasses name their partner model (``partner``: a key of
    :data:`~stocoll.collisions.PARTNER_MODELS`). Parameters: ``settings``
    (:class:`~stocoll.collisions.settings.StochasticConfig`, or its fields as
    keywords), ``restitution`` ``e_c``, ``seed`` and ``stream`` (the cloud's
    name) of the random stream.
    """

    partner = ""
    participants = 1
    stochastic = True
    needs_flow_timescales = True
    output_variables = STOCHASTIC_VARIABLES
    # partners are drawn per real particle from counters of its id; the estimates and counts are reduced
    runs_on_ranks = True

    def __init__(self, settings: StochasticConfig | None = None, *, restitution: float = 1.0, seed: int = 0,
                 stream: str = "particles", **fields):
        if settings is None:
            settings = StochasticConfig(**fields)
        elif fields:
            settings = settings.model_copy(update=fields)
        s = settings
        self.settings = s
        self.restitution = float(restitution)
        self.stream = stream
        self.frequency = FREQUENCY_ALGORITHMS[s.frequency](s.number_density)
        self.rpp_model = RPP_MODELS[s.rpp_model]
        self.coefficients = PARTNER_MODELS[self.partner]
        given = {k: (None if getattr(s, k) == "online" else float(getattr(s, k)))
                 for k in ("q_p2", "q_fatp2", "r_fp", "st_t")}
        self.estimates = ModelStatistics(s.estimates_window, given)
        self._given = given
        self.key = stream_key(s.seed if s.seed is not None else seed, stream)
        self.collision_seconds = None  # fused with the push
        self.unrecorded = 0
        self.lagrangian_time = math.nan
        self.taylor_time = math.nan
        self._warned_dt = False
        self._last_probability = 0.0
        self.capacity = 0
        self._bound = None
        self.cells = None
        self.last_inputs: dict[str, float] = {k: math.nan for k in STOCHASTIC_VARIABLES}

    @classmethod
    def from_config(cls, cloud_config) -> "StochasticCollisions":
        """The model of a cloud from its configuration section: its ``stochastic`` settings, ``restitution``,
        ``seed``, and its ``name`` as the random stream.
        """
        return cls(cloud_config.stochastic, restitution=cloud_config.restitution, seed=cloud_config.seed,
                   stream=cloud_config.name)

    @classmethod
    def check_config(cls, cloud_config) -> None:
        """Refuse, from the settings alone, an ``R_fp`` and ``R_pp`` given as numbers that break Eq. 26 (the
        covariance bound), unless ``covariance = 'project'``."""
        cls._check_foreign_settings(cloud_config)
        s = cloud_config.stochastic
        if isinstance(s.r_fp, str) or s.covariance == "project":
            return
        st_t = s.st_t if not isinstance(s.st_t, str) else math.nan
        z = s.zaichik_z if not isinstance(s.zaichik_z, str) else math.nan
        r_pp = RPP_MODELS[s.rpp_model](st_t, s.r_fp, z, s.rpp)
        if not math.isfinite(r_pp):
            return  # known only at run time
        try:
            PARTNER_MODELS[cls.partner](s.r_fp, r_pp, 1.0, 1.0, s.covariance)
        except CovarianceError as err:
            raise ValueError(f"cloud {cloud_config.name!r}: stochastic.r_fp = {s.r_fp:g} with R_pp = {r_pp:.4g} "
                             f"(rpp_model {s.rpp_model!r}): {err}") from None

    #: whether the model forms its pairs in cells (``stochastic.subcells``, ``stochastic.lists``,
    #: ``stochastic.pairing``, ``stochastic.collide_every``, ``stochastic.acceptance``)
    pairs_in_cells = False
    #: whether the model's partner can be correlated with the particle beyond the fluid's state
    #: (``stochastic.residual_correlation``)
    correlated_residuals = False

    @classmethod
    def _check_foreign_settings(cls, cloud_config) -> None:
        """Refuse the settings of other models: the pair model's (``stochastic.subcells`` other than 1,
        ``stochastic.lists`` other than 'auto', ``stochastic.pairing`` other than 'random',
        ``stochastic.collide_every`` other than 1, ``stochastic.acceptance`` other than 'poisson') for a model
        that has no pairs of cells, and
        ``stochastic.residual_correlation`` other than 0 for a model whose partner is not drawn from the fluid's
        state."""
        s = cloud_config.stochastic
        name, model = cloud_config.name, cloud_config.collisions
        if not cls.pairs_in_cells:
            for key, default in (("subcells", 1), ("lists", "auto"), ("pairing", "random"), ("collide_every", 1),
                                 ("acceptance", "poisson")):
                if getattr(s, key) != default:
                    raise ValueError(f"cloud {name!r}: stochastic.{key} = {getattr(s, key)!r} with collisions = "
                                     f"{model!r}: only the pair model forms pairs in cells; allowed: {default!r}, "
                                     f"or collisions = 'pairs'")
        if not cls.correlated_residuals and s.residual_correlation != 0.0:
            raise ValueError(f"cloud {name!r}: stochastic.residual_correlation = {s.residual_correlation!r} with "
                             f"collisions = {model!r}: only CSOP on the fluid's state ('csop-acceleration', "
                             f"'csop-fluid-acceleration') correlates its partner with the particle beyond the "
                             f"fluid's state; allowed: 0")

    def describe(self) -> str:
        """One-line description: model and frequency algorithm (e.g. ``CSOP-LFA (local n_p)``), ``R_pp`` model,
        ``g0`` model and restitution coefficient ``e_c``.
        """
        s = self.settings
        return (f"{self.name.upper()}-{self.frequency.describe()}, R_pp {s.rpp_model}, g0 {s.g0}, "
                f"e_c = {self.restitution:g}")

    def __repr__(self) -> str:
        return f"{type(self).__name__}(frequency={self.settings.frequency!r}, rpp_model={self.settings.rpp_model!r})"

    # -- binding to a cloud -------------------------------------------------------------------------
    def bind(self, cloud, length: float, grid_points: int, dt: float, substeps: int, comm=None) -> None:
        """Per-cloud constants and work arrays: box side ``length`` [m], grid points per side, fluid step
        ``dt`` [s] and its particle ``substeps`` (again only when one of them changed); ``comm`` the ranks the
        cloud is spread over (its estimates, counts and number density are those of the whole cloud)."""
        self.comm = comm if comm is not None else SerialComm()
        total = int(self.comm.allreduce_sum(cloud.count))
        if self._bound == (total, length, grid_points, dt, substeps):
            return
        s = self.settings
        self._bound = (total, length, grid_points, dt, substeps)
        self.total = total
        self.diameter = cloud.diameter
        self.length = length
        self.n = grid_points
        self.dt = dt
        self.substeps = substeps
        self.dtp = dt / substeps
        self.collision_step = self.dtp  # the time over which a pass collides (the pair model's may be longer)
        volume = length**3
        self.number_density = s.weight * max(total - 1.0, 0.0) / volume  # partners: the other parcels
        self.volume_fraction = volume_fraction(s.weight * total, length, cloud.diameter)
        self.g0 = radial_distribution(s.g0, self.volume_fraction)
        self._bind_classes(cloud, volume)
        self.inv_block_volume = 1.0 / (27.0 * (length / grid_points) ** 3)
        self.cells = (CellStatistics(s.estimate_cells, length, s.estimates_window, self._given)
                      if s.estimates == "cells" else None)
        self.coefs = np.zeros((1 if self.cells is None else s.estimate_cells**3, 4))
        self.nchunks = -1
        self._size_work(cloud.count)
        shape = (grid_points,) * 3 if self.frequency.local else (0, 0, 0)
        self.counts = np.zeros((self.classes,) + shape if self.frequency.local else (1,) + shape, dtype=np.int32)
        self._work = np.zeros(shape, dtype=np.int32)
        self.count_frame = whole_frame(grid_points)

    def _bind_classes(self, cloud, volume: float) -> None:
        """The size classes' constants: the class-pair table ``pairs`` (see ``PAIR_COLUMNS``), each class's
        estimates, counts and partner number densities, and the contact values ``g_ik`` (the mixture form
        of the ``g0`` model, :func:`~stocoll.collisions.frequency.contact_values`). One class: a table the
        kernels do not read."""
        s = self.settings
        self.classes = cloud.classes
        self.pairs = np.zeros((self.classes, self.classes, PAIR_COLUMNS))
        self.class_p = np.zeros(self.classes)
        self.class_estimates = []
        if self.classes == 1:
            return
        if s.estimates == "cells":
            raise ValueError(f"cloud {self.stream!r}: stochastic.estimates = 'cells' with {self.classes} size "
                             f"classes: the estimates per cell are of one class (allowed with size classes: "
                             f"'global')")
        sizes = cloud.sizes
        k = self.classes
        self.class_totals = np.asarray(self.comm.allreduce_sum(np.bincount(cloud.size_class, minlength=k)),
                                       dtype=np.int64)
        real = s.weight * self.class_totals / volume  # number density of each class [1/m^3]
        self.partner_density = np.maximum(real[None, :] - s.weight * np.eye(k) / volume, 0.0)  # not itself
        self.volume_fraction = float(np.sum(real * math.pi * np.asarray(sizes.diameters) ** 3 / 6.0))
        self.g_pairs = contact_values(s.g0, sizes.diameters, real)
        self.distances = sizes.contact_distances()
        m = sizes.relative_masses()
        self.pairs[:, :, 3] = (1.0 + self.restitution) * m[None, :] / (m[:, None] + m[None, :])
        if self.frequency.name == "lfa":
            self.pairs[:, :, 4] = self.g_pairs * math.pi * self.distances**2 * self.dtp
            self.pairs[:, :, 5] = self.partner_density
        self.class_estimates = [ModelStatistics(s.estimates_window, self._given) for _ in range(k)]

    def _size_work(self, count: int) -> None:
        """Per-chunk work arrays for ``count`` particles (on MPI ranks the count changes as particles migrate)."""
        nchunks = (count + CHUNK - 1) // CHUNK
        if nchunks == self.nchunks:
            return
        self.nchunks = nchunks
        self.records = np.empty((RECORD_FIELDS, self.nchunks * self.capacity))
        self.record_count = np.zeros(self.nchunks, dtype=np.int64)
        self.sums = np.zeros((self.nchunks, self.classes, 4))
        self.draws = np.empty((self.nchunks, 2, CHUNK))

    # -- inputs -------------------------------------------------------------------------------------
    def initialize(self, cloud, kernels) -> None:
        """Start the on-line estimates from the initial state of the cloud (bound with :meth:`bind`)."""
        moments = cloud_moments(cloud, cloud.mover.drag_law)[:4] if cloud.count else (0.0,) * 4
        if self.comm.size > 1:  # the whole cloud's means: the sums over the ranks over its count
            moments = self.comm.allreduce_sum(np.array(moments) * cloud.count) / self.total
        self.estimates.update(moments, self.dt)
        self._update_classes(cloud, self.dt)
        if self.cells is not None:
            self.cells.update(cloud.x, cloud.v, cloud.uf, self.dt, self.comm)

    def _update_classes(self, cloud, dt: float, sums: np.ndarray | None = None) -> None:
        """Blend a sample of each size class's moments into its estimates: ``sums`` (K, 4) the whole cloud's sums
        per class (default: computed from this rank's particles and reduced)."""
        if self.classes == 1:
            return
        if sums is None:
            sums = self.comm.allreduce_sum(class_moments(cloud, cloud.mover.drag_law)[0])
        for k, est in enumerate(self.class_estimates):
            est.update(sums[k] / max(int(self.class_totals[k]), 1), dt)

    def set_flow(self, lagrangian_time: float, taylor_time: float) -> None:
        """Latest fluid time scales [s]: ``T_L`` for ``St_t`` and the Taylor time for Zaichik's ``z``."""
        self.lagrangian_time = lagrangian_time
        self.taylor_time = taylor_time

    def _lagrangian_time(self) -> float:
        t = self.settings.lagrangian_time
        return float(t) if not isinstance(t, str) else self.lagrangian_time

    def model_inputs(self) -> dict[str, float]:
        """``R_fp, R_pp, St_t``, variances and the GFA frequency the model uses now; raises on invalid ones."""
        s = self.settings
        est = self.estimates
        t_l = self._lagrangian_time()
        st_t = est.st_t(t_l)
        z = s.zaichik_z if not isinstance(s.zaichik_z, str) else (self.taylor_time / t_l if t_l > 0 else math.nan)
        r_fp = est.r_fp
        r_pp = self.rpp_model(st_t, r_fp, z, s.rpp)
        if not math.isfinite(r_pp):
            raise CovarianceError(
                f"cloud {self.stream!r}: the R_pp model {s.rpp_model!r} has no value yet (St_t = {st_t!r}, "
                f"T_L = {t_l!r} s); give lagrangian_time [s] or st_t in [particles.stochastic]")
        sp2 = est.sigma_p2
        sf2 = est.sigma_f2
        a, b, c, r_pp_used = self._coefficients(r_fp, r_pp, sp2, sf2, "")
        f_gfa = gfa_frequency(self.g0, self.diameter, self.number_density, sp2, r_fp)
        self.coefs[:] = (a, b, c, collision_probability(f_gfa, self.dtp))
        if self.cells is not None:
            self._cell_coefficients(st_t, z)
        if self.classes > 1:
            f_gfa = self._class_coefficients(t_l, z)
        return {"a": a, "b": b, "c": c, "r_fp": r_fp, "r_pp": r_pp_used, "st_t": st_t, "q_p2": 1.5 * sp2,
                "f_gfa": f_gfa}

    def _coefficients(self, r_fp, r_pp, sp2, sf2, where: str):
        try:
            return self.coefficients(r_fp, r_pp, sp2, sf2, self.settings.covariance)
        except CovarianceError as err:
            hint = (" (the particles still move with the fluid: hold the collisions off with "
                    "[particles.stochastic] start_step; the paper waits 100 steps)" if abs(r_fp) > 0.999 else "")
            raise CovarianceError(f"cloud {self.stream!r}{where}: {err}{hint}") from None

    def _class_coefficients(self, t_l: float, z: float) -> float:
        """The class-pair table from each class's estimates: partner coefficients of a class with itself from the
        partner model (Eq. 15 or 30, ``R_pp`` from its model with the class's ``St_t`` and ``R_fp``), with
        another class from :func:`~stocoll.collisions.partner.cross_class_coefficients` with
        ``R_pp,ik = sqrt(R_pp,ii R_pp,kk)`` (both classes' own; the ``rfp2`` model gives ``R_fp,i R_fp,k``: the
        classes correlated through the fluid only); the GFA's pair frequencies (Eq. 45 per pair,
        :func:`~stocoll.collisions.frequency.pair_frequency`), each class's ``P`` and its partners' class
        probabilities. Returns the cloud's mean GFA frequency [1/s]."""
        s = self.settings
        est = self.class_estimates
        k = self.classes
        sp2 = [e.sigma_p2 for e in est]
        sf2 = [e.sigma_f2 for e in est]
        r_fp = [e.r_fp for e in est]
        r_pp = []
        for i in range(k):
            rp = self.rpp_model(est[i].st_t(t_l), r_fp[i], z, s.rpp)
            if not math.isfinite(rp):
                raise CovarianceError(f"cloud {self.stream!r}: the R_pp model {s.rpp_model!r} has no value yet for "
                                      f"size class {i}; give lagrangian_time [s] or st_t in [particles.stochastic]")
            r_pp.append(rp)
        f = np.zeros((k, k))
        for i in range(k):
            for j in range(k):
                where = f", size classes {i} and {j}"
                if i == j:
                    a, b, c, _ = self._coefficients(r_fp[i], r_pp[i], sp2[i], sf2[i], where)
                else:
                    try:
                        a, b, c = cross_class_coefficients(self.partner, r_fp[i], r_fp[j],
                                                           math.sqrt(max(r_pp[i] * r_pp[j], 0.0)), sp2[i], sp2[j],
                                                           sf2[i], s.covariance)
                    except CovarianceError as err:
                        raise CovarianceError(f"cloud {self.stream!r}{where}: {err}") from None
                self.pairs[i, j, :3] = (a, b, c)
                f[i, j] = pair_frequency(self.g_pairs[i, j], self.distances[i, j], self.partner_density[i, j],
                                         sp2[i], sp2[j], r_fp[i], r_fp[j])
        total = f.sum(axis=1)
        for i in range(k):
            self.class_p[i] = collision_probability(float(total[i]), self.dtp)
            if self.frequency.name == "gfa":
                self.pairs[i, :, 4] = np.cumsum(f[i]) / total[i] if total[i] > 0 else 1.0
                self.pairs[i, -1, 4] = 1.0
        self.coefs[:, 3] = float(self.class_p.max())  # sizes the record buffer
        return float(np.sum(total * self.class_totals) / self.total)

    def _cell_coefficients(self, st_t: float, z: float) -> None:
        """``self.coefs`` per estimate cell from the cell's sigma_p^2, sigma_f^2 and R_fp (R_pp from its model
        with the cloud's St_t and the cell's R_fp)."""
        s = self.settings
        sp2, sf2, r_fp = self.cells.inputs(self.estimates)
        for e in range(sp2.size):
            r_pp = self.rpp_model(st_t, float(r_fp[e]), z, s.rpp)
            a, b, c, _ = self._coefficients(float(r_fp[e]), r_pp, float(sp2[e]), float(sf2[e]),
                                            f", estimate cell {e} of {sp2.size}")
            f = gfa_frequency(self.g0, self.diameter, self.number_density, float(sp2[e]), float(r_fp[e]))
            self.coefs[e] = (a, b, c, collision_probability(f, self.dtp))

    def inputs(self) -> dict[str, float]:
        """The model's inputs of the last step (the keys of ``output_variables``:
        ``stocoll.collisions.stochastic.STOCHASTIC_VARIABLES``)."""
        return self.last_inputs

    def attributes(self) -> dict:
        out = {"restitution": self.restitution}
        out.update({f"stochastic_{k}": (v if not isinstance(v, bool) else int(v))
                    for k, v in self.settings.model_dump().items() if v is not None})
        return out

    # -- stepping -----------------------------------------------------------------------------------
    def _ensure_capacity(self, probability: float) -> None:
        expected = CHUNK * self.substeps * min(probability, 1.0)
        want = int(expected + 6.0 * math.sqrt(expected) + 16)
        if want > self.capacity:
            self.capacity = max(want, 2 * self.capacity)
            self.records = np.empty((RECORD_FIELDS, self.nchunks * self.capacity))

    def advance(self, cloud, ctx) -> list[CollisionRecords]:
        """One fluid step of the cloud: ``substeps`` pushes, each followed by the stochastic collisions."""
        if self._bound is None:  # used without a phase: meet the cloud now (dt_sub x substeps is dt to round-off)
            self.bind(cloud, ctx.length, ctx.grid_points, ctx.dt * ctx.substeps, ctx.substeps)
        self._size_work(cloud.count)
        step, time = ctx.step, ctx.time
        active = self._active(step, time)
        inp = self._inputs_or_nothing(active)
        if active:
            prob = collision_probability(inp["f_gfa"], self.dtp)
            guess = self.frequency.capacity_guess(max(prob, float(self.coefs[:, 3].max())), self._last_probability)
            self._ensure_capacity(1.5 * guess)
            if self.frequency.local:
                self._count_blocks(cloud, ctx.kernels, ctx.domain)
        else:
            self.coefs[:] = 0.0
            self._ensure_capacity(0.0)
        common = (cloud.x, cloud.v, cloud.uf, cloud.inv_tau_stokes, cloud.re_coef, cloud.ids, ctx.points, ctx.frame,
                  ctx.inv_dx, self.length, self.dtp, self.substeps, cloud.mover.codes, cloud.gravity, cloud.impulse,
                  active, self.coefs, 1 if self.cells is None else self.cells.side, cloud.size_class, self.pairs,
                  self.class_p, self.restitution, self.key, step,
                  (ZIG_K, ZIG_W, ZIG_F), self.records, self.record_count, self.sums, self.capacity, self.draws)
        kernel = getattr(ctx.kernels, self.frequency.kernel)
        kernel(*common, *self.frequency.kernel_arguments(self))
        return self._finish_step(cloud, active, inp, time)

    def rate_arguments(self) -> tuple[np.ndarray, np.ndarray]:
        """The LFA kernel's ``rate`` and ``state_coefs``: none here (the partner is conditioned on ``u_f``)."""
        return NO_RATE, NO_STATE_COEFFICIENTS

    def _active(self, step: int, time: float) -> bool:
        """Whether the collisions are on in fluid step ``step`` at ``time`` [s] (``start_step``, ``start_time``)."""
        s = self.settings
        return step >= s.start_step and time >= s.start_time - 1e-12

    def _inputs_or_nothing(self, active: bool) -> dict[str, float]:
        """The model's inputs (:meth:`model_inputs`) while the collisions are on, zeros before."""
        names = ("a", "b", "c", "r_fp", "r_pp", "st_t", "q_p2", "f_gfa")
        return self.model_inputs() if active else dict.fromkeys(names, 0.0)

    def _finish_step(self, cloud, active: bool, inp: dict, time: float, records=None,
                     collisions: int | None = None) -> list[CollisionRecords]:
        """After a step's kernel: its records (``records``, or those of the chunk buffers), the whole cloud's
        collisions (``collisions`` on this rank, counting each real participant; default: the records')
        and time-step check, the on-line estimates from the chunk sums, and the inputs written to the time
        series."""
        comm = self.comm
        here = int(self.record_count.sum()) if collisions is None else int(collisions)
        if records is None:
            records = self._collect(here, time) if active else []
        if active:
            total = int(comm.allreduce_sum(here))  # the whole cloud's collisions
            self._last_probability = total / (self.total * self.substeps)
            self._check_time_step(self.frequency.frequency(inp["f_gfa"], total / (self.total * self.dt)))
        class_sums = comm.allreduce_sum(self.sums.sum(axis=0))  # (K, 4): the whole cloud's, per size class
        self.estimates.update(class_sums.sum(axis=0) / self.total, self.dt)
        self._update_classes(cloud, self.dt, class_sums)
        if self.cells is not None:
            self.cells.update(cloud.x, cloud.v, cloud.uf, self.dt, comm)
        if not active:
            inp = dict.fromkeys(inp, math.nan)
        self.last_inputs = {"model_r_fp": inp["r_fp"], "model_r_pp": inp["r_pp"], "model_st_t": inp["st_t"],
                            "model_q_p2": inp["q_p2"], "model_frequency_gfa": inp["f_gfa"],
                            "collisions_unrecorded": float(self.unrecorded)}
        return records

    def collide(self, cloud, step: int, substep: int, kernels) -> list[CollisionRecords]:
        """The collisions of one sub-step alone, on a cloud its caller has pushed (one's own Euler–Lagrange
        code; :mod:`stocoll.collide`): the on-line estimates first take the cloud as it is, then each particle
        tries one collision drawn as in sub-step ``substep`` of fluid step ``step``; ``cloud.v`` is updated."""
        self.estimates.update(cloud_moments(cloud, cloud.mover.drag_law)[:4], self.dtp)
        self._update_classes(cloud, self.dtp)
        if self.cells is not None:
            self.cells.update(cloud.x, cloud.v, cloud.uf, self.dtp)
        inp = self.model_inputs()
        prob = collision_probability(inp["f_gfa"], self.dtp)
        guess = self.frequency.capacity_guess(max(prob, float(self.coefs[:, 3].max())), self._last_probability)
        self._size_work(cloud.count)
        self._ensure_capacity(1.5 * guess / self.substeps)  # one sub-step, not a fluid step
        if self.frequency.local:
            self._count_blocks(cloud, kernels)
        kernel = getattr(kernels, self.frequency.collision_kernel)
        kernel(cloud.x, cloud.v, cloud.uf, cloud.ids, self.length, self.coefs,
               1 if self.cells is None else self.cells.side, cloud.size_class, self.pairs, self.class_p,
               self.restitution, self.key, step, substep,
               (ZIG_K, ZIG_W, ZIG_F), self.records, self.record_count, self.capacity, self.draws,
               *self.frequency.collision_arguments(self))
        total = int(self.record_count.sum())
        self._last_probability = total / cloud.count
        self.last_inputs = {"model_r_fp": inp["r_fp"], "model_r_pp": inp["r_pp"], "model_st_t": inp["st_t"],
                            "model_q_p2": inp["q_p2"], "model_frequency_gfa": inp["f_gfa"],
                            "collisions_unrecorded": float(self.unrecorded)}
        return self._collect(total, step * self.dt + substep * self.dtp)

    def _count_blocks(self, cloud, kernels, domain=None) -> None:
        """The LFA's block counts (:func:`~stocoll.collisions.frequency.block_counts`) into ``counts`` (K, ...):
        of each size class."""
        parts = [cloud.x] if self.classes == 1 else [cloud.x[:, cloud.size_class == k] for k in range(self.classes)]
        layers = []
        for k, x in enumerate(parts):
            out = self.counts[k] if self.counts.shape[1:] == self._work.shape else None
            counts, self.count_frame = kernels.block_counts(x, self.length, self.n, self._work, out, domain)
            self._work = self._work if self._work.shape == counts.shape else np.empty_like(counts)
            layers.append(counts)
        self.counts = layers[0][None] if self.classes == 1 else np.stack(layers)

    def _collect(self, total: int, time: float) -> list[CollisionRecords]:
        """This step's records; grow the buffer if a chunk overflowed."""
        cap = self.capacity
        kept = np.minimum(self.record_count, cap)
        mask = (np.arange(cap)[None, :] < kept[:, None]).ravel()
        rec = self.records[:, mask]
        f = rec[9:12]
        classes = rec[12:14].astype(np.int64) if self.classes > 1 else None
        # the real particle's update factor (1 + e_c) m_k / (m_i + m_k); the partner is not updated
        factors = (np.stack([self.pairs[classes[0], classes[1], 3], np.zeros(classes.shape[1])])
                   if classes is not None else np.array([[0.5 * (1.0 + self.restitution)], [0.0]]))
        out = [CollisionRecords(rec[0:3], rec[3:6], rec[6:9], f, f, total, time, classes=classes, factors=factors)]
        dropped = total - int(kept.sum())
        if dropped:
            self.unrecorded += dropped
            log.warning("cloud %s: %d collisions of step not recorded for the PDFs (buffer of %d per chunk full); "
                        "growing it", self.stream, dropped, cap)
            self.capacity *= 2
            self.records = np.empty((RECORD_FIELDS, self.nchunks * self.capacity))
        return out

    def _check_time_step(self, frequency: float) -> None:
        if not self._warned_dt and frequency * self.collision_step > 0.1:
            self._warned_dt = True
            fewer = "" if self.collision_step == self.dtp else " or a smaller stochastic.collide_every"
            log.warning("cloud %s: collision time step %.3g s exceeds tau_c/10 = %.3g s (collision frequency %.4g "
                        "1/s; paper Sect. 3.4): more particle_substeps%s are advised", self.stream, self.collision_step,
                        0.1 / frequency, frequency, fewer)

    def state(self) -> dict:
        """Checkpoint state: the on-line estimates (whole cloud and cells), the count of unrecorded collisions,
        the last measured collision probability per sub-step, the record buffer's capacity, whether the time step
        was warned about, and the last fluid time scales ``T_L`` and Taylor time [s].
        """
        return {"estimates": self.estimates.state(), "unrecorded": self.unrecorded,
                "class_estimates": {str(k): e.state() for k, e in enumerate(self.class_estimates)},
                "cells": self.cells.state() if self.cells is not None else {},
                "last_probability": self._last_probability, "warned_dt": int(self._warned_dt),
                "capacity": self.capacity,
                "lagrangian_time": self.lagrangian_time, "taylor_time": self.taylor_time}

    def load_state(self, d: dict) -> None:
        """Restore the state of :meth:`state` (after :meth:`bind`: the record buffer is resized to it)."""
        self.estimates.load_state(d["estimates"])
        saved = d.get("class_estimates", {})
        for k, e in enumerate(self.class_estimates):
            e.load_state(saved[str(k)])
        if self.cells is not None:
            self.cells.load_state(d["cells"])
        self.unrecorded = int(d["unrecorded"])
        self._last_probability = float(d["last_probability"])
        self.capacity = int(d.get("capacity", 0))  # the record buffer as it was: the same records are kept
        self.records = np.empty((RECORD_FIELDS, self.nchunks * self.capacity))
        self._warned_dt = bool(int(d["warned_dt"]))
        self.lagrangian_time = float(d["lagrangian_time"])
        self.taylor_time = float(d["taylor_time"])


@COLLISION_MODELS.register("sop")
class SOP(StochasticCollisions):
    """Stochastic one-particle model of Sommerfeld (2001): partner velocity Eq. 15, correlated with the
    real particle's by ``R_pp`` only."""

    partner = "sop"


@COLLISION_MODELS.register("csop")
class CSOP(StochasticCollisions):
    """Correlated stochastic one-particle model (paper Sect. 3): partner velocity Eq. 30, correlated with the
    real particle's (``R_pp``) and with the fluid it sees (``R_fp``)."""

    partner = "csop"
