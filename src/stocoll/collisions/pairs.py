"""The pair model: random pairs of the particles of each collision cell, both partners updated.

The neighbour model (:mod:`.neighbour`) updates the real particle alone, so a
partner keeps its velocity after giving its normal component away. The pair
model takes DSMC's other step too (Bird 1994): in each sub-step the particles
of each collision cell are shuffled into disjoint pairs, and each pair collides
as two real particles do. The collision cells are the grid cells, or with
``subcells = s`` each grid cell cut into ``s^3`` cubes of side ``h = dx / s``
(DSMC's subcells, which bring the partners nearer):

1. at the start of each fluid step, or after every push (``lists``, see
   below), the cloud's particles are listed per collision cell, by id within a
   cell (the cells are the rank's, and a rank owns the particles in its
   block); the cells holding two or more are listed too;
2. after each push of each sub-step the ``N_c`` particles of a cell are put in
   a random order (Philox, keyed by the cell and the sub-step) and paired
   first with second, third with fourth, ... (one left over if ``N_c`` is odd);
   with ``pairing = 'nearest'`` each particle in that order not yet paired
   takes the nearest of those after it (DSMC's nearest-neighbour selection,
   LeBeau et al. 2003, in disjoint pairs), with ``'closest'`` the closest two
   of the cell first, then the closest two of the rest, and so on: the
   partners are nearer, and the pairs of a cell, and so the acceptance
   below, as many;
3. a pair collides with probability ``P = 1 - exp(-g0 pi d^2 dt n_c |w| / q)``,
   ``n_c = (N_c - 1) / h^3``, ``q = 2 floor(N_c / 2) / N_c`` the chance to be
   in a pair: each particle then collides at the LFA's rate ``g0 pi d^2 n_c |w|``
   (Eq. 36, with the local ``n_p`` of its own cell);
4. the impact point is uniform on the cross-section (Eqs. 31–35) and both
   partners are updated, ``v1' = v1 - (1 + e_c)/2 (w.k) k``, ``v2' = v2 + (1 +
   e_c)/2 (w.k) k`` (Eq. 11): momentum is kept in every collision, and the energy
   too when ``e_c = 1``.

With ``collide_every = k`` the pairs are formed and collide after every ``k``-th push only, over the
collision time step ``dt_c = k dt_p`` (``dt_p`` the push's sub-step; ``kappa`` above has ``dt_c``): DSMC's
collision step, longer than the motion's where the collisions allow it (the paper's bound ``dt_c <=
tau_c / 10``, Sect. 3.4, is checked with ``dt_c``). Lists after every push are then made before each
pass, from the present positions. A pair of expected collisions ``x = g0 pi d^2 n_c |w| dt_c / q`` collides
with probability ``1 - exp(-x)`` (``acceptance = 'poisson'``, Eq. 46: the chance of one collision or more),
so a particle's mean collisions in a pass fall short of the kinetic ``f_c dt_c`` by the fraction
``<x^2> / (2 <x>)`` to first order (``k`` times the shortfall at one push per pass), or with probability
``min(1, x)`` (``'linear'``, DSMC's), whose mean is ``f_c dt_c`` exactly while ``x <= 1``: at most one
collision per particle and pass either way.

Lists made at the start of the fluid step serve its sub-steps, and a
particle moves up to a tenth of a cell before its last pair. Such lists
favour the pairs that are leaving their cell; a collision turns half of them
back, so the pairs gather a little. In a gas without fluid
(``tests/validation/test_pair_gas.py``, 20 steps) the mean number of others
in a particle's cell grows by 0.8 %, and by 4 % in cells of half the side,
where the rate then runs 3.5 % above the algorithm's expectation; with lists
after every push, neither is seen. ``lists = 'push'`` makes them after
every push, from the present positions (on one process where most collision
cells are empty, from the lists of the push before:
:func:`~stocoll.collisions.cells.resort_by_cell`; else afresh); ``'step'`` once
per fluid step; ``'auto'`` after every push with subcells, else once per
step. On ranks, with lists after every push, the particles that crossed a
rank's faces since the start of the fluid step visit the rank whose block
they are in for the pairs, and their velocities go back (two all-to-all
exchanges per sub-step), so the pairs are those of one process.

The partners are real particles of the same cell, seeing nearly the same
fluid, and nothing of the cloud's statistics (``R_fp``, ``R_pp``, ``St_t``)
enters. Pairs, acceptance and impact points depend on the ids, the cells and
the Philox counters only: the same results on any number of threads or ranks.
A sub-step is a push of every particle and then the pairs of every cell, two
passes instead of the stochastic models' one fused pass.
"""

from __future__ import annotations

import logging
import math

import numba
import numpy as np
from numba import njit, prange

from ..particles.kernels import CHUNK
from ..philox import counter, philox4x32, uniform
from .cells import cell_lists, min_image, rank_cells
from .model import COLLISION_MODELS, CollisionRecords
from .partner import impact_normal
from .real import RealPartnerCollisions
from .stochastic import _TWO_PI, _chunk_sums

__all__ = ["PairCollisions", "collide_pairs", "crowded_cells", "moment_sums", "pair_lists"]

pair_lists = cell_lists  # the pair model's lists: the particles of each cell, by id

log = logging.getLogger("stocoll")

#: cells of two or more particles per chunk of the pair pass (each chunk has its own slots for records)
CELL_CHUNK = 4096
#: fields of a pair record: v1 (3), v2 (3), k (3), u_f of 1 (3), u_f of 2 (3)
PAIR_RECORD_FIELDS = 15


#: lists after a push on one process are made from the last ones (:func:`~stocoll.collisions.cells.resort_by_cell`)
#: where the collision cells outnumber the particles this many times, else afresh (the counting sort, whose
#: cost is the cells' and the particles' number; the re-sort's is the particles' and the movers' sort)
SPARSE_CELLS = 4

#: ``stochastic.pairing`` -> the code :func:`collide_pairs` takes
PAIRINGS = {"random": 0, "nearest": 1, "closest": 2}
#: ``stochastic.acceptance`` -> the code :func:`collide_pairs` takes
ACCEPTANCES = {"poisson": 0, "linear": 1}


def lists_after_every_push(settings) -> bool:
    """Whether the stochastic ``settings`` make the pair lists after every push (``lists = 'push'``, or
    ``'auto'`` with subcells) rather than once per fluid step."""
    return settings.lists == "push" or (settings.lists == "auto" and settings.subcells > 1)


@njit(cache=True, inline="always")
def _global_cell(c, frame, m1, m2):
    """The index on the whole grid (``n^3`` cells, C order) of local cell ``c`` of the frame."""
    n = frame[0]
    k = c % m2
    j = (c // m2) % m1
    i = c // (m1 * m2)
    gi = (i + frame[1]) % n
    gj = (j + frame[2]) % n
    gk = (k + frame[3]) % n
    return (gi * n + gj) * n + gk


@njit(cache=True, nogil=True)
def crowded_cells(starts, frame, shape, run_lo, run_hi, run_cell):
    """The cells of the lists ``starts`` (over the cells ``frame`` and ``shape`` say) that hold two or more
    particles: their first and past-last places in the lists, ``run_lo``, ``run_hi``, and their index on
    the whole grid, ``run_cell``; returns their number. Only these can hold a pair."""
    m1, m2 = shape[1], shape[2]
    r = 0
    for c in range(starts.size - 1):
        if starts[c + 1] - starts[c] >= 2:
            run_lo[r] = starts[c]
            run_hi[r] = starts[c + 1]
            run_cell[r] = _global_cell(c, frame, m1, m2)
            r += 1
    return r


@njit(cache=True, nogil=True, inline="always")
def _distance2(x, p, q, length):
    """The squared periodic distance of particles ``p`` and ``q`` (positions ``x`` (3, m)) in a box of side
    ``length`` (a cell of the lists of the step's start may straddle a periodic face)."""
    r2 = 0.0
    for k in range(3):
        d = min_image(x[k, q] - x[k, p], length)
        r2 += d * d
    return r2


@njit(cache=True, nogil=True, inline="always")
def _nearest_in_turn(x, work, lo, size, length):
    """Reorder ``work[lo:lo + size]`` so that its entries ``2h, 2h + 1`` are the pairs of nearest neighbours
    in turn (DSMC's virtual subcells, LeBeau et al. 2003, in disjoint pairs): the entry at ``2h`` (the first
    not yet paired, in the shuffled order) with the nearest of the entries after it (the first of equals),
    periodic distances in a box of side ``length``."""
    # the last two of an even cell pair up without a search (so do the cells of two)
    for a in range(lo, lo + size - 2, 2):
        p = work[a]
        best = a + 1
        near = math.inf
        for b in range(a + 1, lo + size):
            r2 = _distance2(x, p, work[b], length)
            if r2 < near:
                near = r2
                best = b
        t = work[a + 1]
        work[a + 1] = work[best]
        work[best] = t


@njit(cache=True, nogil=True, inline="always")
def _closest_first(x, work, lo, size, length):
    """Reorder ``work[lo:lo + size]`` so that its entries ``2h, 2h + 1`` are the closest two of those not
    yet paired, for ``h = 0, 1, ...`` (greedy matching by distance; the first of equals in the shuffled
    order), periodic distances in a box of side ``length``."""
    for a in range(lo, lo + size - 2, 2):  # the last two of an even cell pair up without a search
        bi = a
        bj = a + 1
        near = math.inf
        for i in range(a, lo + size - 1):
            p = work[i]
            for j in range(i + 1, lo + size):
                r2 = _distance2(x, p, work[j], length)
                if r2 < near:
                    near = r2
                    bi = i
                    bj = j
        # the pair to places a, a + 1 (a <= bi < bj: the first swap leaves place bj alone)
        t = work[a]
        work[a] = work[bi]
        work[bi] = t
        t = work[a + 1]
        work[a + 1] = work[bj]
        work[bj] = t


@njit(cache=True, parallel=True, nogil=True, fastmath=False)
def collide_pairs(x, v, uf, ids, order, run_lo, run_hi, run_cell, nruns, kappa, restitution, key, step, substep,
                  pairing, acceptance, length, work, records, record_count, capacity):
    """The pair collisions of one sub-step (see the module docstring), ``v`` updated in place.

    ``pairing`` (:data:`PAIRINGS`) 1: the shuffled particles of a cell are paired each with the nearest (periodic distance in a
    box of side ``length``, positions ``x`` (3, m)) of those after it in the shuffled order, taken in turn
    (first with its nearest, then the first not yet paired with its nearest, ...); 2: the closest two
    first, then the closest two of the rest, ...; 0: first with second, third with fourth, ... and ``x``
    is not read.

    ``order`` the particles listed by cell and by id within a cell; ``run_lo[e]:run_hi[e]`` its entries of
    crowded cell ``e < nruns`` (two or more particles), ``run_cell[e]`` that cell's index on the whole grid
    of collision cells (:func:`crowded_cells`, :func:`~stocoll.collisions.cells.crowded_runs`);
    ``kappa`` = ``g0 pi d^2 dt_c / h^3`` [m] (``h`` the collision cell's side, ``dt_c`` the collision time
    step); ``acceptance`` (:data:`ACCEPTANCES`) 0: a pair of expected collisions ``x`` collides with
    probability ``1 - exp(-x)``, 1: ``min(1, x)``; ``restitution`` ``e_c``; Philox
    ``key`` (2,), fluid ``step`` and ``substep``; ``work`` (m,) int64 scratch for the shuffled cells.
    Outputs: ``records`` (``PAIR_RECORD_FIELDS``, chunks * capacity) the first ``capacity`` collisions of
    each chunk of ``CELL_CHUNK`` crowded cells, ``record_count`` (chunks,) the collisions per chunk (0 past
    the last chunk)."""
    chunks = (nruns + CELL_CHUNK - 1) // CELL_CHUNK
    half = 0.5 * (1.0 + restitution)
    k0 = np.uint64(key[0])
    k1 = np.uint64(key[1])
    for ch in prange(record_count.size):
        m = 0
        base = ch * capacity
        for e in range(ch * CELL_CHUNK, min(ch * CELL_CHUNK + CELL_CHUNK, nruns) if ch < chunks else 0):
            lo = run_lo[e]
            size = run_hi[e] - lo
            g = run_cell[e]
            for a in range(size):
                work[lo + a] = order[lo + a]
            # Fisher-Yates from the cell's counter: the same shuffle on any rank and thread count
            c0, c1, c2, c3 = counter(g, step, substep, 1 << 20)
            for a in range(size - 1, 0, -1):
                r = philox4x32(c0, c1, c2, c3 + np.uint64(a), k0, k1)
                b = min(int(uniform(r[0]) * (a + 1)), a)
                t = work[lo + a]
                work[lo + a] = work[lo + b]
                work[lo + b] = t
            pairs = size // 2
            rate = kappa * (size - 1) * size / (2.0 * pairs)  # kappa (N_c - 1) / q: x = rate |w|
            if pairing == 1:
                _nearest_in_turn(x, work, lo, size, length)
            elif pairing == 2:
                _closest_first(x, work, lo, size, length)
            for h in range(pairs):
                p = work[lo + 2 * h]
                q = work[lo + 2 * h + 1]
                w0 = v[0, p] - v[0, q]
                w1 = v[1, p] - v[1, q]
                w2 = v[2, p] - v[2, q]
                wabs = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
                first = min(ids[p], ids[q])
                d0, d1, d2, d3 = counter(first, step, substep, 0)
                r = philox4x32(d0, d1, d2, d3, k0, k1)
                chance = -math.expm1(-rate * wabs) if acceptance == 0 else min(rate * wabs, 1.0)
                if wabs > 0.0 and uniform(r[0]) < chance:
                    inv = 1.0 / wabs
                    kx, ky, kz = impact_normal(w0 * inv, w1 * inv, w2 * inv, uniform(r[1]), _TWO_PI * uniform(r[2]))
                    if m < capacity:
                        o = base + m
                        records[0, o] = v[0, p]
                        records[1, o] = v[1, p]
                        records[2, o] = v[2, p]
                        records[3, o] = v[0, q]
                        records[4, o] = v[1, q]
                        records[5, o] = v[2, q]
                        records[6, o] = kx
                        records[7, o] = ky
                        records[8, o] = kz
                        records[9, o] = uf[0, p]
                        records[10, o] = uf[1, p]
                        records[11, o] = uf[2, p]
                        records[12, o] = uf[0, q]
                        records[13, o] = uf[1, q]
                        records[14, o] = uf[2, q]
                    j = half * (w0 * kx + w1 * ky + w2 * kz)  # w.k > 0: approaching
                    v[0, p] -= j * kx
                    v[1, p] -= j * ky
                    v[2, p] -= j * kz
                    v[0, q] += j * kx
                    v[1, q] += j * ky
                    v[2, q] += j * kz
                    m += 1
        record_count[ch] = m


@njit(cache=True, parallel=True, nogil=True)
def moment_sums(v, uf, re_coef, inv_tau_stokes, law, size_class, sums):
    """Per chunk of particles the sums of ``v.v, u_f.u_f, v.u_f, 1/tau_p`` (as the fused stochastic kernels
    write them) into ``sums`` (nchunks, K, 4)."""
    npart = v.shape[1]
    for ch in prange(sums.shape[0]):
        lo = ch * CHUNK
        hi = min(lo + CHUNK, npart)
        _chunk_sums(v, uf, re_coef, inv_tau_stokes, law, lo, hi, size_class, sums, ch)


@COLLISION_MODELS.register("pairs")
class PairCollisions(RealPartnerCollisions):
    """Random pairs of the particles of each collision cell (a grid cell, or one of its ``subcells^3``
    cubes) collide as real pairs, both updated (see the module docstring). Takes the ``stochastic`` settings of
    SOP and CSOP; ``frequency = 'lfa'`` and ``number_density = 'local'`` only (the pairs are local), one size
    class and ``weight = 1``."""

    key = "pairs"
    partners = "the partners are the particles of the same collision cell"
    participants = 2  # both partners are the cloud's
    pairs_in_cells = True

    def describe(self) -> str:
        s = self.settings
        where = "each grid cell" if s.subcells == 1 else f"each of the {s.subcells}^3 subcells of a grid cell"
        push = lists_after_every_push(s)
        kind = {"random": "random pairs", "nearest": "nearest neighbours in turn",
                "closest": "the closest two first"}[s.pairing]
        every = "" if s.collide_every == 1 else f", colliding after every {s.collide_every} pushes"
        accept = "" if s.acceptance == "poisson" else ", P = min(1, x)"
        return (f"pairs-LFA ({kind} of {where}, both updated; lists {'after every push' if push else 'per step'}"
                f"{every}{accept}), g0 {s.g0}, e_c = {self.restitution:g}")

    def bind(self, cloud, length, grid_points, dt, substeps, comm=None) -> None:
        super().bind(cloud, length, grid_points, dt, substeps, comm)
        self.subcells = self.settings.subcells
        self.every_push = lists_after_every_push(self.settings)
        self.pairing = PAIRINGS[self.settings.pairing]
        self.acceptance = ACCEPTANCES[self.settings.acceptance]
        self.every = self.settings.collide_every
        if substeps % self.every:
            raise ValueError(f"cloud {self.stream!r}: stochastic.collide_every = {self.every} does not divide the "
                             f"{substeps} particle sub-steps of a fluid step; allowed: a divisor of {substeps}")
        self.collision_step = self.every * self.dtp
        self.cells_per_side = grid_points * self.subcells
        self.kappa = (self.g0 * math.pi * self.diameter**2 * self.collision_step
                      / (length / self.cells_per_side) ** 3)
        self.starts = self.order = self.work = self.pair_count = self.pair_records = None
        self.runs = np.zeros((3, 0), dtype=np.int64)  # crowded cells: first and past-last entry, cell
        self.nruns = 0
        self.pair_capacity = 0
        self._sorted = None  # the lists after every push: ids and cells in the sorted order, scratch

    def _lists(self, x, ids, kernels, domain, expected: int) -> None:
        """Lists of the rank's collision cells of the particles ``x``, ``ids`` ((3, m), (m,)), of which
        ``expected`` are in the rank's block (all of them at the start of a fluid step; after a push, those
        still in it and the guests :meth:`_guests` brought)."""
        shape, frame = rank_cells(domain, self.n, self.subcells)
        cells = int(np.prod(shape))
        if self.starts is None or self.starts.size != cells + 1:
            self.starts = np.zeros(cells + 1, dtype=np.int64)
        m = x.shape[1]
        self._size_lists(m, cells)
        listed = kernels.pair_lists(x, ids, self.cells_per_side / self.length, frame, shape, self.starts, self.order,
                                     numba.get_num_threads())
        if listed != expected:
            raise RuntimeError(f"cloud {self.stream!r}: {expected - listed} particles outside this rank's block "
                               "where its cells were listed; the pair model needs each rank to hold the particles "
                               "of its cells")
        self.nruns = int(kernels.crowded_cells(self.starts, frame, shape, *self.runs))

    def _size_lists(self, m: int, cells: int) -> None:
        """Lists and records for ``m`` particles in ``cells`` collision cells of this rank."""
        if self.order is None or self.order.size < m:
            self.order = np.empty(int(1.2 * m) + 16, dtype=np.int64)
            self.work = np.empty_like(self.order)
        most = min(cells, self.order.size // 2)  # crowded cells: two particles at least
        if self.runs.shape[1] < most:
            self.runs = np.zeros((3, most), dtype=np.int64)
        chunks = (most + CELL_CHUNK - 1) // CELL_CHUNK
        if self.pair_count is None or self.pair_count.size != chunks:
            self.pair_count = np.zeros(chunks, dtype=np.int64)

    def _resorted(self, cloud, kernels) -> None:
        """One process, after a push: the lists of the present positions made from those of the last push
        (:func:`~stocoll.collisions.cells.resort_by_cell`), or afresh the first time or when the particles
        changed in number."""
        m = cloud.count
        n = self.cells_per_side
        st = self._sorted
        if st is None or st["keys"].size != m:
            scale = int(cloud.ids.max()) + 1 if m else 1
            if float(n) ** 3 * scale >= 2.0**62:  # the combined key would not fit: lists afresh every time
                self._lists(cloud.x, cloud.ids, kernels, None, m)
                return
            st = self._sorted = {"scale": scale, "index_of": np.empty(scale, dtype=np.int64), "layout": None,
                                 **{k: np.empty(m, dtype=np.int64)
                                    for k in ("keys", "cells", "before", "moved", "moved_at")}}
        kernels.cell_keys(cloud.x, n / self.length, n, st["keys"])
        if st["layout"] is None:
            self._lists(cloud.x, cloud.ids, kernels, None, m)
            st["cells"][:] = st["keys"][self.order[:m]]
        else:
            if st["layout"] is not cloud.ids:  # reordered in memory (every reorder makes new arrays)
                kernels.places_of(cloud.ids, st["layout"][self.order[:m]], st["index_of"], st["before"])
            else:
                st["before"][:] = self.order[:m]
            self._size_lists(m, n**3)
            kernels.resort_by_cell(st["keys"], cloud.ids, st["scale"], st["before"], st["cells"], self.order,
                                   self.work, st["moved"], st["moved_at"])
            self.nruns = int(kernels.crowded_runs(st["cells"], *self.runs))
        st["layout"] = cloud.ids

    def _ensure_pair_capacity(self, probability: float) -> None:
        """Record slots per chunk of crowded cells for a per-particle collision ``probability`` per sub-step
        (all the collisions are of the particles of crowded cells: ``total / crowded`` per such cell on
        average, a bound for one rank)."""
        expected = CELL_CHUNK * max(self.total / max(self.nruns, 1), 1.0) * min(probability, 1.0) / 2.0
        want = max(int(expected + 6.0 * math.sqrt(expected) + 16), self.pair_capacity)
        chunks = self.pair_count.size
        if self.pair_records is None or self.pair_records.shape[1] != chunks * want:
            self.pair_capacity = want
            self.pair_records = np.empty((PAIR_RECORD_FIELDS, chunks * want))

    def advance(self, cloud, ctx) -> list[CollisionRecords]:
        """One fluid step: the cell lists, then after every ``collide_every``-th push of every particle the
        pairs."""
        if self._bound is None:
            self.bind(cloud, ctx.length, ctx.grid_points, ctx.dt * ctx.substeps, ctx.substeps)
        self._size_work(cloud.count)
        step, time = ctx.step, ctx.time
        active = self._active(step, time)
        inp = self._inputs_or_nothing(active)
        out = []
        every_push = self.every_push  # lists of the present positions (see the module docstring)
        if active:  # a particle's chance to collide in a pass
            probability = 1.5 * max(self._last_probability * self.every,
                                    -math.expm1(-inp["f_gfa"] * self.collision_step))
        if active and not every_push:
            self._lists(cloud.x, cloud.ids, ctx.kernels, ctx.domain, cloud.count)
        here = 0
        # the pairs after every collide_every-th push (at sub-step s); the pushes between them in one call
        passes = range(self.every - 1, self.substeps, self.every) if active else ()
        if not active:
            cloud.mover.advance(cloud, ctx)  # every sub-step in one call
        for s in passes:
            cloud.mover.advance(cloud, ctx, substeps=self.every)
            x, v, uf, ids, back = cloud.x, cloud.v, cloud.uf, cloud.ids, None
            if every_push and ctx.domain is not None and ctx.domain.ranks > 1:
                x, v, uf, ids, back = self._guests(cloud, ctx.domain)
                self._lists(x, ids, ctx.kernels, ctx.domain, back[0])
            elif every_push and self.cells_per_side**3 > SPARSE_CELLS * cloud.count:
                self._resorted(cloud, ctx.kernels)  # most cells empty: the counting sort would walk them all
            elif every_push:
                self._lists(x, ids, ctx.kernels, None, cloud.count)
                self._sorted = None  # the re-sort's state is of older lists
            self._ensure_pair_capacity(probability)
            ctx.kernels.collide_pairs(x, v, uf, ids, self.order, *self.runs, self.nruns, self.kappa,
                                      self.restitution, self.key, step, s, self.pairing, self.acceptance,
                                      self.length, self.work,
                                      self.pair_records, self.pair_count, self.pair_capacity)
            if back is not None:
                self._send_guests_home(cloud, v, back, ctx.domain)
            out.append(self._pair_records(time))
            here += int(self.pair_count.sum())
        ctx.kernels.moment_sums(cloud.v, cloud.uf, cloud.re_coef, cloud.inv_tau_stokes, cloud.mover.codes[1],
                    cloud.size_class, self.sums)
        # a pair's collision is a collision of each of its two particles
        return self._finish_step(cloud, active, inp, time, records=out, collisions=2 * here)

    def _guests(self, cloud, domain):
        """After a push on ranks: this rank's particles now in another rank's block are sent there, as guests,
        and the particles of other ranks now in this block come here (one all-to-all). Returns the arrays the
        pairs are made of (the rank's own particles first, then the guests by rank) and what
        :meth:`_send_guests_home` needs: ``(particles in the block, {rank: indices sent}, {rank: (first,
        last) guest from it})``."""
        owner = domain.owners(cloud.x)
        me = domain.rank
        away = owner != me
        sent = {int(r): np.flatnonzero(owner == r) for r in np.unique(owner[away])}
        outgoing = [None] * domain.ranks
        for r, sel in sent.items():
            outgoing[r] = (cloud.x[:, sel], cloud.v[:, sel], cloud.uf[:, sel], cloud.ids[sel])
        incoming = domain.comm.alltoall(outgoing)
        parts = [(cloud.x, cloud.v, cloud.uf, cloud.ids)]
        spans, first = {}, cloud.count
        for r, part in enumerate(incoming):
            if part is not None and r != me:
                parts.append(part)
                spans[r] = (first, first + part[3].size)
                first += part[3].size
        inside = cloud.count - int(np.count_nonzero(away)) + (first - cloud.count)
        if len(parts) == 1:
            return cloud.x, cloud.v, cloud.uf, cloud.ids, (inside, sent, spans)
        x, v, uf = (np.concatenate([p[k] for p in parts], axis=1) for k in range(3))
        ids = np.concatenate([p[3] for p in parts])
        return x, v, uf, ids, (inside, sent, spans)

    def _send_guests_home(self, cloud, v, back, domain) -> None:
        """The guests' velocities after the pairs back to their ranks (one all-to-all), and this rank's own
        particles' into the cloud."""
        _, sent, spans = back
        if v is not cloud.v:
            cloud.v[...] = v[:, :cloud.count]
        outgoing = [None] * domain.ranks
        for r, (lo, hi) in spans.items():
            outgoing[r] = v[:, lo:hi]
        for r, part in enumerate(domain.comm.alltoall(outgoing)):
            if part is not None and r in sent:
                cloud.v[:, sent[r]] = part

    def _pair_records(self, time: float) -> CollisionRecords:
        """This sub-step's records (the buffer grows for the next step if a chunk overflowed)."""
        cap = self.pair_capacity
        kept = np.minimum(self.pair_count, cap)
        mask = (np.arange(cap)[None, :] < kept[:, None]).ravel()
        rec = self.pair_records[:, mask]
        total = int(self.pair_count.sum())
        dropped = total - int(kept.sum())
        if dropped:
            self.unrecorded += dropped
            log.warning("cloud %s: %d collisions of a sub-step not recorded for the PDFs (buffer of %d per chunk "
                        "full); growing it", self.stream, dropped, cap)
            self.pair_capacity = 2 * cap
            self.pair_records = np.empty((PAIR_RECORD_FIELDS, self.pair_count.size * self.pair_capacity))
        factors = np.full((2, 1), 0.5 * (1.0 + self.restitution))
        return CollisionRecords(rec[0:3], rec[3:6], rec[6:9], rec[9:12], rec[12:15], total, time, factors=factors)
