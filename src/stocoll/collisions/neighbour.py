"""The neighbour stochastic model: LFA collisions with a real neighbour as the partner.

SOP and CSOP draw a fictitious partner from a model of the joint
distribution of ``(v1, u_f, v2)`` (Eqs. 15, 30). Where colliding particles
are not typical of the cloud (clusters, high ``|w|``) that model is not the
distribution real collisions sample, and CSOP-LFA keeps too much energy
(``docs/reproduction.md``). The neighbour model takes the partner from the
real particles instead, in the spirit of DSMC's pair selection (Bird 1994):

1. at the start of each fluid step the cloud's particles are listed per grid
   cell, with their velocities then (:func:`neighbour_lists`);
2. after each push of each sub-step a particle draws one entry uniformly
   from the ``N_b`` entries of the 3x3x3 block of cells around the cell it is
   in (the LFA's block, paper Fig. 5); drawing itself is no collision;
3. the partner's velocity ``v2`` is that entry's, and the collision is
   accepted with ``1 - exp(-g0 pi d^2 dt (N_b / V_b) |v1 - v2|)``, ``V_b =
   27 dx^3``, so that with itself left out the expected rate is the LFA's
   ``g0 pi d^2 n_p |w|`` with ``n_p = (N_b - 1) / V_b`` (Eq. 36);
4. impact point and update of the real particle alone as in SOP and CSOP
   (Eqs. 31–35 and 11).

Each particle picks and is picked by the same rule, so the pairs that collide
are exchangeable: the colliding pairs' distribution is symmetric in the two
partners, and on average the collisions keep the energy (``S_p = 0``) and
change ``q_fp`` only as far as the partners see different fluid, as real
pairs do; no ``R_fp`` or ``R_pp`` enters. The partner's velocity is the one
it had at the start of the fluid step (up to ``dt_f``, a few per cent of
``tau_p``, old). The entries of a cell are in the order of the particles'
ids and the cells of a block in a fixed order, so the pick depends on the
Philox draw alone: the same on any number of threads or MPI ranks (a rank
lists the particles of its block and of the ``COUNT_GHOST_CELLS`` cell
layers around it, the others' sent by one exchange per fluid step).
"""

from __future__ import annotations

import logging
import math

import numba
import numpy as np
from numba import njit, prange

from ..particles.kernels import CHUNK, add_impulse, push_one
from ..philox import counter, philox4x32, uniform
from .cells import cell_lists
from .frequency import COUNT_GHOST_CELLS
from .model import COLLISION_MODELS
from .real import RealPartnerCollisions
from .stochastic import _TWO_PI, _chunk_sums, _collide, _count_cell, _relative_velocity, _store

__all__ = ["NeighbourCollisions", "advance_neighbour", "neighbour_lists"]

log = logging.getLogger("stocoll")


@njit(cache=True, nogil=True)
def neighbour_lists(x, v, ids, inv_dx, frame, shape, starts, order, entry_v, entry_id, chunks):
    """The particles ``x, v, ids`` ((3, m), (3, m), (m,)) listed per grid cell of the cells ``frame`` holds
    (``shape`` (3,), as :func:`stocoll.collisions.frequency.block_counts`), by id within a cell
    (:func:`~stocoll.collisions.cells.cell_lists`: ``starts`` (cells + 1,), ``order`` (m,)), with their
    velocities and ids copied in list order into ``entry_v`` (3, m) and ``entry_id`` (m,); ``chunks`` the
    lists' ranges of cells made in parallel. Returns the number listed."""
    listed = cell_lists(x, ids, inv_dx, frame, shape, starts, order, chunks)
    for e in range(listed):
        p = order[e]
        entry_v[0, e] = v[0, p]
        entry_v[1, e] = v[1, p]
        entry_v[2, e] = v[2, p]
        entry_id[e] = ids[p]
    return listed


@njit(cache=True, inline="always")
def _block_entry(i, j, k, r, starts, m1, m2, m0):
    """The ``r``-th entry of the 3x3x3 block of cells around local cell ``(i, j, k)``: cells in the order of
    ``(di, dj, dk)`` from -1 to 1, entries of a cell in the lists' order; -1 if the block has fewer. The three
    cells along the last axis are one run of entries unless the block wraps there."""
    inner = 1 <= k <= m2 - 2
    for di in range(-1, 2):
        a = (i + di) % m0
        for dj in range(-1, 2):
            base = (a * m1 + (j + dj) % m1) * m2
            if inner:
                lo = starts[base + k - 1]
                size = starts[base + k + 2] - lo
                if r < size:
                    return lo + r
                r -= size
                continue
            for dk in range(-1, 2):
                c = base + (k + dk) % m2
                size = starts[c + 1] - starts[c]
                if r < size:
                    return starts[c] + r
                r -= size
    return -1


@njit(cache=True, inline="always")
def _neighbour_collision(x0, x1, x2, v0, v1, v2, f0, f1, f2, pid, step, s, half, k0, k1, records, o, record,
                         inv_dx, n, rate, w_max, counts, count_frame, starts, entry_v, entry_id):
    """One try of one particle after its push in sub-step ``s`` (see the module docstring); ``rate`` =
    ``g0 pi d^2 dt / V_b`` [m], ``w_max`` [m/s] a bound of ``|w|``. A first draw below ``P_max = 1 -
    exp(-rate N_b w_max)`` picks the partner (most particles stop there: the block is not walked), a
    second below ``P(|w|) / P_max`` accepts, so a collision has probability ``P(|w|)`` exactly while
    ``|w| <= w_max``. Returns the new velocity, whether it collided and whether ``|w|`` exceeded the bound."""
    i, j, k = _count_cell(x0, x1, x2, inv_dx, n, counts, count_frame)
    size = counts[0, i, j, k]
    if size < 2:
        return v0, v1, v2, False, False
    c0, c1, c2, c3 = counter(pid, step, s, 0)
    r = philox4x32(c0, c1, c2, c3, k0, k1)
    p_max = -math.expm1(-rate * size * w_max)
    if uniform(r[0]) >= p_max:
        return v0, v1, v2, False, False
    e = _block_entry(i, j, k, min(int(uniform(r[1]) * size), size - 1), starts, counts.shape[2], counts.shape[3],
                     counts.shape[1])
    if e < 0 or entry_id[e] == pid:
        return v0, v1, v2, False, False
    p0, p1, p2 = entry_v[0, e], entry_v[1, e], entry_v[2, e]
    w0, w1, w2, wabs = _relative_velocity(v0, v1, v2, p0, p1, p2)
    over = wabs > w_max
    if uniform(r[2]) * p_max < -math.expm1(-rate * size * wabs) and wabs > 0.0:
        q = philox4x32(c0, c1, c2, c3 + np.uint64(1), k0, k1)
        beta = uniform(q[0])
        alpha = _TWO_PI * uniform(q[1])
        v0, v1, v2 = _collide(v0, v1, v2, p0, p1, p2, f0, f1, f2, w0, w1, w2, wabs, beta, alpha, half, records, o,
                              record)
        return v0, v1, v2, True, over
    return v0, v1, v2, False, over


@njit(cache=True, parallel=True, nogil=True, fastmath=False)
def advance_neighbour(x, v, uf, inv_tau_stokes, re_coef, ids, u, frame, inv_dx, length, dt_sub, substeps, motion,
                      gravity, impulse, active, restitution, key, step, records, record_count, sums, capacity,
                      rate, w_max, counts, count_frame, starts, entry_v, entry_id, size_class, exceeded):
    """Push every particle ``substeps`` sub-steps of ``dt_sub`` [s] and, if ``active``, try a collision with a
    neighbour after each push (see the module docstring).

    Arguments as :func:`stocoll.collisions.stochastic.advance_lfa`; ``rate`` = ``g0 pi d^2 dt_sub / (27 dx^3)``
    [m], ``w_max`` [m/s] a bound of the relative velocities (``exceeded`` (nchunks,) counts the tries above
    it, whose probability was capped at ``P_max``), ``counts`` (1, m0, m1, m2) the block counts and ``count_frame`` their frame
    (:func:`~stocoll.collisions.frequency.block_counts`), ``starts``, ``entry_v``, ``entry_id`` the lists of
    :func:`neighbour_lists` over the same cells. Outputs as there."""
    interpolation, law, integrator = motion
    g0, g1, g2 = gravity[0], gravity[1], gravity[2]
    n = frame[0]
    npart = x.shape[1]
    nchunks = (npart + CHUNK - 1) // CHUNK
    half = 0.5 * (1.0 + restitution)
    k0 = np.uint64(key[0])
    k1 = np.uint64(key[1])
    for ch in prange(nchunks):
        lo = ch * CHUNK
        hi = min(lo + CHUNK, npart)
        m = 0
        over = 0
        base = ch * capacity
        for s in range(substeps):
            for p in range(lo, hi):
                x0, x1, x2, v0, v1, v2, f0, f1, f2 = push_one(
                    x[0, p], x[1, p], x[2, p], v[0, p], v[1, p], v[2, p], uf[0, p], uf[1, p], uf[2, p],
                    u, frame, inv_dx, length, inv_tau_stokes[p], re_coef[p], dt_sub, interpolation, law, integrator,
                    g0, g1, g2)
                add_impulse(impulse, p, v0 - v[0, p], v1 - v[1, p], v2 - v[2, p], g0, g1, g2, dt_sub)
                if active:
                    v0, v1, v2, hit, above = _neighbour_collision(
                        x0, x1, x2, v0, v1, v2, f0, f1, f2, ids[p], step, s, half, k0, k1, records, base + m,
                        m < capacity, inv_dx, n, rate, w_max, counts, count_frame, starts, entry_v, entry_id)
                    if hit:
                        m += 1
                    if above:
                        over += 1
                _store(x, v, uf, p, x0, x1, x2, v0, v1, v2, f0, f1, f2)
        record_count[ch] = m
        exceeded[ch] = over
        _chunk_sums(v, uf, re_coef, inv_tau_stokes, law, lo, hi, size_class, sums, ch)


@COLLISION_MODELS.register("neighbour")
class NeighbourCollisions(RealPartnerCollisions):
    """LFA collisions whose partner is a real neighbour (a particle of the 3x3x3 block of cells around the
    real particle's), with its velocity at the start of the fluid step; see the module docstring. Takes the
    ``stochastic`` settings of SOP and CSOP; ``frequency = 'lfa'`` and ``number_density = 'local'`` only
    (the partner is local), one size class and ``weight = 1`` (partners are particles of the cloud)."""

    key = "neighbour"
    partners = "the partner is a real particle of the block around the particle's cell"

    def describe(self) -> str:
        return (f"neighbour-LFA (a real partner from the 3x3x3 cells, local n_p), g0 {self.settings.g0}, "
                f"e_c = {self.restitution:g}")

    def bind(self, cloud, length, grid_points, dt, substeps, comm=None) -> None:
        super().bind(cloud, length, grid_points, dt, substeps, comm)
        self.rate = self.g0 * math.pi * self.diameter**2 * self.dtp * self.inv_block_volume
        self.starts = np.zeros(1, dtype=np.int64)
        self.entry_v = np.zeros((3, 0))
        self.entry_id = np.zeros(0, dtype=np.int64)
        self.w_max = 0.0
        self._exceeded = np.zeros(0, dtype=np.int64)
        self.exceeded = 0  # tries whose |w| was above the bound, since the start

    def _bound_relative_velocity(self, cloud) -> float:
        """A bound of ``|w|`` over the step [m/s]: twice the largest of the cloud's speeds and fluid speeds seen
        (drag moves ``v`` towards ``u_f``), over all ranks, with a margin of a quarter for the step's changes."""
        here = 0.0
        if cloud.count:
            here = max(float(np.sqrt(np.max(np.sum(cloud.v * cloud.v, axis=0)))),
                       float(np.sqrt(np.max(np.sum(cloud.uf * cloud.uf, axis=0)))))
        return 2.5 * float(self.comm.allreduce_max(here))

    def _list_neighbours(self, cloud, kernels, domain) -> None:
        """This fluid step's lists: the cloud's particles, and on MPI ranks the others' within
        ``COUNT_GHOST_CELLS`` cells of this rank's block, per cell of the block counts' frame."""
        x, v, ids = cloud.x, cloud.v, cloud.ids
        if domain is not None and domain.ranks > 1:
            width = COUNT_GHOST_CELLS * self.length / self.n
            ghosts = domain.exchange({"x": x, "v": v, "ids": ids}, domain.halo_ranks(x, width))
            x = np.concatenate([x, ghosts["x"]], axis=1)
            v = np.concatenate([v, ghosts["v"]], axis=1)
            ids = np.concatenate([ids, ghosts["ids"]])
        shape = np.array(self.counts.shape[1:], dtype=np.int64)
        cells = int(np.prod(shape))
        if self.starts.size != cells + 1:
            self.starts = np.zeros(cells + 1, dtype=np.int64)
        m = x.shape[1]
        if self.entry_id.size < m:
            self.entry_v = np.empty((3, int(1.2 * m) + 16))
            self.entry_id = np.empty(self.entry_v.shape[1], dtype=np.int64)
            self._order = np.empty(self.entry_v.shape[1], dtype=np.int64)
        kernels.neighbour_lists(np.ascontiguousarray(x), np.ascontiguousarray(v), np.ascontiguousarray(ids), self.n / self.length,
                        self.count_frame, shape, self.starts, self._order, self.entry_v, self.entry_id,
                        numba.get_num_threads())

    def advance(self, cloud, ctx):
        """One fluid step: the block counts and neighbour lists, then the pushes each followed by a try."""
        if self._bound is None:
            self.bind(cloud, ctx.length, ctx.grid_points, ctx.dt * ctx.substeps, ctx.substeps)
        self._size_work(cloud.count)
        if self._exceeded.size != self.nchunks:
            self._exceeded = np.zeros(self.nchunks, dtype=np.int64)
        step, time = ctx.step, ctx.time
        active = self._active(step, time)
        inp = self._inputs_or_nothing(active)
        if active:
            self._ensure_capacity(1.5 * max(self._last_probability,
                                            -math.expm1(-inp["f_gfa"] * self.dtp) if math.isfinite(inp["f_gfa"])
                                            else 0.0))
            self._count_blocks(cloud, ctx.kernels, ctx.domain)
            self._list_neighbours(cloud, ctx.kernels, ctx.domain)
            self.w_max = self._bound_relative_velocity(cloud)
        else:
            self._ensure_capacity(0.0)
        ctx.kernels.stochastic_neighbour(cloud.x, cloud.v, cloud.uf, cloud.inv_tau_stokes, cloud.re_coef, cloud.ids, ctx.points,
                                         ctx.frame, ctx.inv_dx, self.length, self.dtp, self.substeps,
                                         cloud.mover.codes, cloud.gravity, cloud.impulse, active, self.restitution,
                                         self.key, step, self.records, self.record_count, self.sums, self.capacity,
                                         self.rate, self.w_max, self.counts, self.count_frame, self.starts,
                                         self.entry_v, self.entry_id, cloud.size_class, self._exceeded)
        over = int(self.comm.allreduce_sum(int(self._exceeded.sum()))) if active else 0
        if over:
            if not self.exceeded:
                log.warning("cloud %s: %d tries with |w| above the bound %.3g m/s at step %d: their collision "
                            "probability was capped (the bound is 2.5 times the largest speed)", self.stream, over,
                            self.w_max, step)
            self.exceeded += over
        return self._finish_step(cloud, active, inp, time)
