"""Stochastic one-particle collision models: SOP and CSOP with the LFA or GFA frequency (paper Sect. 2.5, 3).

In every particle sub-step of ``dt`` each real particle, after its push, may
collide with a fictitious partner that is generated for it and then
discarded:

1. partner velocity ``v2 = a v1 + b' u_f + c' xi`` (:mod:`.partner`: SOP Eq. 15,
   CSOP Eq. 30), ``xi`` three standard normals;
2. acceptance with probability ``P = 1 - exp(-f_c dt)`` (Eq. 46), ``f_c`` from
   the LFA (Eq. 36: ``g0 pi d^2 n_p(x1) |v1 - v2|``, partner generated for
   every particle) or the GFA (Eq. 45: one ``f_c`` for the cloud, partner
   generated only for accepted collisions) (:mod:`.frequency`);
3. impact point uniform on the cross-section and collision normal ``k`` on the
   approaching side (Eqs. 31–35, :func:`.partner.impact_normal`);
4. the hard-sphere update of the real particle only, equal masses:
   ``v1' = v1 - (1 + e_c)/2 (w.k) k`` (Eq. 11 with the sign trap fixed).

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

from ..particles.kernels import CHUNK, drag_factor, push_one
from ..philox import ZIG_F, ZIG_K, ZIG_W, counter, normal, philox4x32, uniform
from ..statistics.particles import cloud_moments
from . import correlation
from .estimates import CellStatistics, ModelStatistics
from .frequency import (
    FREQUENCY_ALGORITHMS,
    GFA,
    block_counts,
    collision_probability,
    gfa_frequency,
    radial_distribution,
)
from .partner import CovarianceError, impact_normal, partner_coefficients

log = logging.getLogger("stocoll")

#: fields of a collision record, in order: pre-collision v1 (3), partner v2 (3), normal k (3), u_f seen (3)
RECORD_FIELDS = 12
_TWO_PI = 2.0 * math.pi

STOCHASTIC_VARIABLES: dict[str, tuple[str, str]] = {
    "model_r_fp": ("1", "R_fp fed to the collision model (on-line estimate or given)"),
    "model_r_pp": ("1", "R_pp fed to the collision model (from its R_pp model)"),
    "model_st_t": ("1", "St_t fed to the R_pp model"),
    "model_q_p2": ("m^2/s^2", "q_p^2 fed to the collision model"),
    "model_frequency_gfa": ("1/s", "Eq. 45 frequency with the model inputs (the GFA's f_c)"),
    "collisions_unrecorded": ("1", "collisions counted but not recorded for the PDFs (record buffer full)"),
}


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


@njit(cache=True, parallel=True, nogil=True, fastmath=False)
def advance_stochastic(x, v, uf, u, inv_dx, length, inv_tau_stokes, re_coef, ids, dt, substeps, scheme, law,
                       integrator, active, algorithm, lfa_rate, number_density, counts, weight, inv_block_volume,
                       coefs, est_side, restitution, k0, k1, step, kn, wn, fn, records, record_count, capacity,
                       sums):
    """Push every particle ``substeps`` times and, if ``active``, try a stochastic collision after each push.

    Push as :func:`stocoll.particles.kernels.advance`. Collision inputs: ``algorithm``
    (0 LFA, 1 GFA); ``lfa_rate = g0 pi d^2 dt`` [m^3]; ``number_density`` the
    global ``n_p`` [1/m^3], or, if ``counts`` is (N, N, N), the local
    ``n_p = weight (counts[cell] - 1) inv_block_volume`` (``weight`` real particles per computational
    one; ``inv_block_volume = 1 / (27 dx^3)``); ``coefs`` (est_side^3, 4): per
    estimate cell (one cell for global estimates) the partner coefficients
    ``(a, b', c')`` and the GFA's ``P``; ``restitution`` ``e_c``; key
    ``(k0, k1)``, fluid ``step``; ziggurat tables ``kn, wn, fn``.
    Outputs: ``records`` (12, nchunks * capacity) and ``record_count`` (nchunks,)
    (collisions per chunk, may exceed ``capacity``: only the first are recorded);
    ``sums`` (nchunks, 4) the chunk sums of ``v.v, u_f.u_f, v.u_f, 1/tau_p`` at the end.
    """
    n = u.shape[1]
    npart = x.shape[1]
    nchunks = (npart + CHUNK - 1) // CHUNK
    half = 0.5 * (1.0 + restitution)
    k0 = np.uint64(k0)  # keys must stay unsigned: int64 + uint64 would become float64
    k1 = np.uint64(k1)
    local = counts.shape[0] == n
    for ch in prange(nchunks):
        lo = ch * CHUNK
        hi = min(lo + CHUNK, npart)
        m = 0
        base = ch * capacity
        for s in range(substeps):
            for p in range(lo, hi):
                x0, x1, x2, v0, v1, v2, f0, f1, f2 = push_one(
                    x[0, p], x[1, p], x[2, p], v[0, p], v[1, p], v[2, p], uf[0, p], uf[1, p], uf[2, p],
                    u, inv_dx, n, length, inv_tau_stokes[p], re_coef[p], dt, scheme, law, integrator)
                if active:
                    e = 0
                    if est_side > 1:
                        inv_e = est_side / length
                        e = ((min(int(x0 * inv_e), est_side - 1) * est_side + min(int(x1 * inv_e), est_side - 1))
                             * est_side + min(int(x2 * inv_e), est_side - 1))
                    coef_a = coefs[e, 0]
                    coef_b = coefs[e, 1]
                    coef_c = coefs[e, 2]
                    probability = coefs[e, 3]
                    c0, c1, c2, c3 = counter(ids[p], step, s, 0)
                    r = philox4x32(c0, c1, c2, c3, k0, k1)
                    hit = False
                    beta = 0.0
                    alpha = 0.0
                    p0 = 0.0
                    p1 = 0.0
                    p2 = 0.0
                    if algorithm == GFA:
                        if uniform(r[0]) < probability:  # partner only for accepted collisions
                            hit = True
                            beta = uniform(r[1])
                            alpha = _TWO_PI * uniform(r[2])
                            q = philox4x32(c0, c1, c2, c3 + np.uint64(1), k0, k1)
                            p0, p1, p2 = _partner(v0, v1, v2, f0, f1, f2, coef_a, coef_b, coef_c, q, c0, c1, c2, c3,
                                                  k0, k1, kn, wn, fn)
                    else:
                        p0, p1, p2 = _partner(v0, v1, v2, f0, f1, f2, coef_a, coef_b, coef_c, r, c0, c1, c2, c3, k0,
                                              k1, kn, wn, fn)
                    if hit or algorithm != GFA:
                        w0 = v0 - p0
                        w1 = v1 - p1
                        w2 = v2 - p2
                        wabs = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
                        if algorithm != GFA:
                            npl = number_density
                            if local:
                                i = min(int(x0 * inv_dx), n - 1)
                                j = min(int(x1 * inv_dx), n - 1)
                                k = min(int(x2 * inv_dx), n - 1)
                                # the particle's own parcel is not among its partners: with weight W it
                                # would add W - 1 co-located siblings, (W - 1) / (27 dx^3) too many
                                npl = weight * max(counts[i, j, k] - 1.0, 0.0) * inv_block_volume
                            if uniform(r[3]) < -math.expm1(-lfa_rate * npl * wabs):
                                hit = True
                                q = philox4x32(c0, c1, c2, c3 + np.uint64(1), k0, k1)
                                beta = uniform(q[0])
                                alpha = _TWO_PI * uniform(q[1])
                        if hit and wabs > 0.0:
                            inv = 1.0 / wabs
                            kx, ky, kz = impact_normal(w0 * inv, w1 * inv, w2 * inv, beta, alpha)
                            if m < capacity:
                                o = base + m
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
                            m += 1
                            wk = w0 * kx + w1 * ky + w2 * kz  # = |w| sqrt(1 - beta) > 0: approaching
                            g = half * wk
                            v0 -= g * kx
                            v1 -= g * ky
                            v2 -= g * kz
                x[0, p] = x0
                x[1, p] = x1
                x[2, p] = x2
                v[0, p] = v0
                v[1, p] = v1
                v[2, p] = v2
                uf[0, p] = f0
                uf[1, p] = f1
                uf[2, p] = f2
        record_count[ch] = m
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
        sums[ch, 0] = svv
        sums[ch, 1] = sff
        sums[ch, 2] = svf
        sums[ch, 3] = sit


def stream_key(seed: int, name: str) -> tuple[np.uint64, np.uint64]:
    """Philox key of a cloud's collision stream: its seed (low 32 bits; the high ones folded into the second
    word) and a hash of its name."""
    name_hash = zlib.crc32(f"collisions:{name}".encode())
    return np.uint64(seed & 0xFFFFFFFF), np.uint64((name_hash ^ (seed >> 32)) & 0xFFFFFFFF)


class StochasticCollisions:
    """The stochastic collision model of one cloud: inputs, estimates, kernel call and records.

    ``cc`` the cloud's config (``collisions`` 'sop' or 'csop', ``stochastic`` its
    settings), ``cloud`` the :class:`~stocoll.particles.cloud.ParticleCloud`,
    ``statistics`` a :class:`~stocoll.statistics.collisions.CollisionStatistics`
    fed with the records.
    """

    def __init__(self, cc, cloud, length: float, grid_points: int, dt: float, substeps: int, law: int,
                 statistics):
        s = cc.stochastic
        self.cc = cc
        self.settings = s
        self.model = cc.collisions
        self.algorithm = FREQUENCY_ALGORITHMS[s.frequency]
        self.local = s.frequency == "lfa" and s.number_density == "local"
        self.length = length
        self.n = grid_points
        self.dt = dt
        self.substeps = substeps
        self.dtp = dt / substeps
        self.law = law
        self.stats = statistics
        volume = length**3
        represented = s.weight * cloud.count
        self.number_density = s.weight * max(cloud.count - 1.0, 0.0) / volume  # partners: the other parcels
        self.volume_fraction = represented * math.pi * cloud.diameter**3 / 6.0 / volume
        self.g0 = radial_distribution(s.g0, self.volume_fraction)
        self.inv_block_volume = 1.0 / (27.0 * (length / grid_points) ** 3)
        given = {k: (None if getattr(s, k) == "online" else float(getattr(s, k)))
                 for k in ("q_p2", "q_fatp2", "r_fp", "st_t")}
        self.estimates = ModelStatistics(s.estimates_window, given)
        self.cells = (CellStatistics(s.estimate_cells, length, s.estimates_window, given)
                      if s.estimates == "cells" else None)
        self.coefs = np.zeros((1 if self.cells is None else s.estimate_cells**3, 4))
        self.key = stream_key(s.seed if s.seed is not None else cc.seed, cc.name)
        nchunks = (cloud.count + CHUNK - 1) // CHUNK
        self.nchunks = nchunks
        self.capacity = 0
        self.records = np.empty((RECORD_FIELDS, 0))
        self.record_count = np.zeros(nchunks, dtype=np.int64)
        self.sums = np.zeros((nchunks, 4))
        shape = (grid_points,) * 3 if self.local else (0, 0, 0)
        self.counts = np.zeros(shape, dtype=np.int32)
        self._work = np.zeros(shape, dtype=np.int32)
        self._warned_dt = False
        self._last_probability = 0.0
        self.unrecorded = 0
        self.inputs: dict[str, float] = {k: math.nan for k in STOCHASTIC_VARIABLES}
        self.lagrangian_time = math.nan
        self.taylor_time = math.nan

    # -- inputs -------------------------------------------------------------------------------------
    def initialize(self, cloud) -> None:
        """Start the on-line estimates from the initial state of the cloud."""
        vv, ff, vf, inv_tau, _, _ = cloud_moments(cloud, self.law)
        self.estimates.update((vv, ff, vf, inv_tau), self.dt)
        if self.cells is not None:
            self.cells.update(cloud.x, cloud.v, cloud.uf, self.dt)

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
        r_pp = correlation.r_pp(s.rpp_model, st_t=st_t, r_fp=r_fp, z=z, constant=s.rpp)
        if not math.isfinite(r_pp):
            raise CovarianceError(
                f"cloud {self.cc.name!r}: the R_pp model {s.rpp_model!r} has no value yet (St_t = {st_t!r}, "
                f"T_L = {t_l!r} s); give lagrangian_time [s] or st_t in [particles.stochastic]")
        sp2 = est.sigma_p2
        sf2 = est.sigma_f2
        try:
            a, b, c, r_pp_used = partner_coefficients(self.model, r_fp, r_pp, sp2, sf2, s.covariance)
        except CovarianceError as err:
            hint = (" (the particles still move with the fluid: hold the collisions off with "
                    "[particles.stochastic] start_step; the paper waits 100 steps)" if abs(r_fp) > 0.999 else "")
            raise CovarianceError(f"cloud {self.cc.name!r}: {err}{hint}") from None
        f_gfa = gfa_frequency(self.g0, self.cc.diameter, self.number_density, sp2, r_fp)
        self.coefs[:] = (a, b, c, collision_probability(f_gfa, self.dtp))
        if self.cells is not None:
            self._cell_coefficients(r_pp)
        return {"a": a, "b": b, "c": c, "r_fp": r_fp, "r_pp": r_pp_used, "st_t": st_t, "q_p2": 1.5 * sp2,
                "f_gfa": f_gfa}

    def _cell_coefficients(self, r_pp_cloud: float) -> None:
        """``self.coefs`` per estimate cell from the cell's sigma_p^2, sigma_f^2 and R_fp (R_pp from the cloud's
        St_t, or the cell's R_fp^2 for the 'rfp2' model)."""
        s = self.settings
        sp2, sf2, r_fp = self.cells.inputs(self.estimates)
        for e in range(sp2.size):
            r_pp = r_fp[e] ** 2 if s.rpp_model == "rfp2" else r_pp_cloud
            try:
                a, b, c, _ = partner_coefficients(self.model, float(r_fp[e]), r_pp, float(sp2[e]), float(sf2[e]),
                                                  s.covariance)
            except CovarianceError as err:
                raise CovarianceError(f"cloud {self.cc.name!r}, estimate cell {e} of {sp2.size}: {err}") from None
            f = gfa_frequency(self.g0, self.cc.diameter, self.number_density, float(sp2[e]), float(r_fp[e]))
            self.coefs[e] = (a, b, c, collision_probability(f, self.dtp))

    # -- stepping -----------------------------------------------------------------------------------
    def _ensure_capacity(self, probability: float) -> None:
        expected = CHUNK * self.substeps * min(probability, 1.0)
        want = int(expected + 6.0 * math.sqrt(expected) + 16)
        if want > self.capacity:
            self.capacity = max(want, 2 * self.capacity)
            self.records = np.empty((RECORD_FIELDS, self.nchunks * self.capacity))

    def advance(self, cloud, velocity, inv_dx: float, scheme: int, integrator: int, step: int, time: float) -> None:
        """One fluid step of the cloud: ``substeps`` pushes, each followed by the stochastic collisions."""
        s = self.settings
        active = step >= s.start_step and time >= s.start_time - 1e-12
        inp = self.model_inputs() if active else dict.fromkeys(("a", "b", "c", "r_fp", "r_pp", "st_t", "q_p2",
                                                                 "f_gfa"), 0.0)
        prob = collision_probability(inp["f_gfa"], self.dtp)
        if not active:
            self.coefs[:] = 0.0
        lfa_rate = self.g0 * math.pi * self.cc.diameter**2 * self.dtp
        if active:
            guess = max(prob, float(self.coefs[:, 3].max()))
            if self.algorithm != GFA:
                guess = max(self._last_probability, guess)
            self._ensure_capacity(1.5 * guess)
            if self.local:
                block_counts(cloud.x, self.length, self.n, self._work, self.counts)
        else:
            self._ensure_capacity(0.0)
        k0, k1 = self.key
        advance_stochastic(cloud.x, cloud.v, cloud.uf, velocity, inv_dx, self.length, cloud.inv_tau_stokes,
                           cloud.re_coef, cloud.ids, self.dtp, self.substeps, scheme, self.law, integrator, active,
                           self.algorithm, lfa_rate, self.number_density, self.counts, self.settings.weight,
                           self.inv_block_volume,
                           self.coefs, 1 if self.cells is None else self.cells.side, self.cc.restitution, k0, k1,
                           step, ZIG_K, ZIG_W, ZIG_F, self.records, self.record_count, self.capacity, self.sums)
        total = int(self.record_count.sum())
        if active:
            self._collect(total, time)
            self._last_probability = total / (cloud.count * self.substeps)
            self._check_time_step(inp["f_gfa"] if self.algorithm == GFA else total / (cloud.count * self.dt))
        self.estimates.update(self.sums.sum(axis=0) / cloud.count, self.dt)
        if self.cells is not None:
            self.cells.update(cloud.x, cloud.v, cloud.uf, self.dt)
        if not active:
            inp = dict.fromkeys(inp, math.nan)
        self.inputs = {"model_r_fp": inp["r_fp"], "model_r_pp": inp["r_pp"], "model_st_t": inp["st_t"],
                       "model_q_p2": inp["q_p2"], "model_frequency_gfa": inp["f_gfa"],
                       "collisions_unrecorded": float(self.unrecorded)}

    def _collect(self, total: int, time: float) -> None:
        """Hand this step's records to the statistics; grow the buffer if a chunk overflowed."""
        cap = self.capacity
        kept = np.minimum(self.record_count, cap)
        mask = (np.arange(cap)[None, :] < kept[:, None]).ravel()
        rec = self.records[:, mask]
        f = rec[9:12]
        self.stats.add_records(rec[0:3], rec[3:6], rec[6:9], f, f, total, time)
        dropped = total - int(kept.sum())
        if dropped:
            self.unrecorded += dropped
            log.warning("cloud %s: %d collisions of step not recorded for the PDFs (buffer of %d per chunk full); "
                        "growing it", self.cc.name, dropped, cap)
            self.capacity *= 2
            self.records = np.empty((RECORD_FIELDS, self.nchunks * self.capacity))

    def _check_time_step(self, frequency: float) -> None:
        if not self._warned_dt and frequency * self.dtp > 0.1:
            self._warned_dt = True
            log.warning("cloud %s: particle time step %.3g s exceeds tau_c/10 = %.3g s (collision frequency %.4g 1/s;"
                        " paper Sect. 3.4): more particle_substeps are advised", self.cc.name, self.dtp,
                        0.1 / frequency, frequency)

    def state(self) -> dict:
        return {"estimates": self.estimates.state(), "unrecorded": self.unrecorded,
                "cells": self.cells.state() if self.cells is not None else {},
                "last_probability": self._last_probability, "warned_dt": int(self._warned_dt),
                "capacity": self.capacity,
                "lagrangian_time": self.lagrangian_time, "taylor_time": self.taylor_time}

    def load_state(self, d: dict) -> None:
        self.estimates.load_state(d["estimates"])
        if self.cells is not None:
            self.cells.load_state(d["cells"])
        self.unrecorded = int(d["unrecorded"])
        self._last_probability = float(d["last_probability"])
        self.capacity = int(d.get("capacity", 0))  # the record buffer as it was: the same records are kept
        self.records = np.empty((RECORD_FIELDS, self.nchunks * self.capacity))
        self._warned_dt = bool(int(d["warned_dt"]))
        self.lagrangian_time = float(d["lagrangian_time"])
        self.taylor_time = float(d["taylor_time"])
