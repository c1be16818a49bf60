"""Which rank owns which particles, and the part of the velocity field each rank reads.

:class:`WholeDomain` is the serial case: every particle is here and the field is
read whole, periodically. :class:`BlockDomain` splits the particles by the
physical blocks of a distributed field (slabs or pencils):

- a particle is owned by the rank whose block holds its grid cell
  ``i = floor(x N / L)`` along every split axis (the cell the interpolation
  kernels compute, so owner and stencil always agree);
- each rank reads the velocity of its block plus a ghost layer on each side
  of each split axis, ``below = s_below + margin`` and ``above = s_above + margin``
  planes, with the stencil's reach ``(s_below, s_above)`` (trilinear ``(0, 1)``,
  tricubic ``(1, 2)``) and ``margin`` = ``MARGIN`` (1) cells for the particles'
  displacement within one fluid step (they migrate after each step);
- after each fluid step :meth:`BlockDomain.migrate` sends every particle that
  left the block to its new owner (one all-to-all exchange), with all its
  arrays, and refuses a step in which a particle went further than
  ``margin`` cells beyond its block (it would have read outside the ghost
  layer; :meth:`BlockDomain.check_reach` makes that check alone).

Ghost layers are filled with ``Sendrecv`` of boundary planes, one split axis
after the other with the layers of the earlier axes included, so the corners
of a pencil's layer are filled too.
"""

from __future__ import annotations

import copy

import numpy as np

from ..parallel import SerialComm

__all__ = ["BlockDomain", "WholeDomain", "GhostLayerError"]

#: cells a particle may move beyond its rank's block within one fluid step
MARGIN = 1
#: reach of each interpolation's stencil below and above the particle's cell, by kernel code
STENCIL_REACH = {0: (0, 1), 1: (1, 2)}


class GhostLayerError(RuntimeError):
    """A particle moved further in one step than the ghost layer of the velocity field allows."""


def cells(x: np.ndarray, inv_dx: float, n: int) -> np.ndarray:
    """Grid cell of each coordinate as the interpolation kernels compute it (``_cell``), int64."""
    i = (x * inv_dx).astype(np.int64)
    i[i >= n] -= n
    return i


class WholeDomain:
    """One rank: every particle is its own and the field is read whole."""

    ranks = 1
    rank = 0
    migrated = 0
    comm = SerialComm()

    def field(self, velocity: np.ndarray):
        """``(velocity, frame)`` the kernels read; here the field itself."""
        return velocity, None

    def keep_owned(self, cloud) -> None:
        """Keep every particle: one rank owns them all."""

    def migrate(self, cloud) -> int:
        """No particle leaves the one rank: returns 0."""
        return 0

    def check_reach(self, cloud) -> None:
        """Nothing to check: the whole field is read, so no particle leaves a ghost layer."""

    def gathered(self, cloud):
        """The whole cloud: the cloud itself."""
        return cloud

    def describe(self) -> str:
        """One-line description: ``one rank``."""
        return "one rank"


class BlockDomain:
    """Particles split by the physical blocks of a distributed field (see the module docstring).

    Parameters
    ----------
    comm : stocoll.parallel.MPIComm
    blocks : list of ``((a0, b0), (a1, b1), (a2, b2))``
        Every rank's physical block (global grid-point ranges), by rank.
    grid_points : int
        ``N``.
    length : float
        ``L`` [m].
    interpolations : iterable of int
        Kernel codes of the clouds' interpolations (the widest sets the ghost layer).
    """

    def __init__(self, comm, blocks, grid_points: int, length: float, interpolations=(1,)):
        self.comm = comm
        self.rank = comm.rank
        self.ranks = comm.size
        self.n = int(grid_points)
        self.length = float(length)
        self.inv_dx = self.n / self.length
        self.blocks = [tuple(tuple(ab) for ab in b) for b in blocks]
        reach = [STENCIL_REACH[int(c)] for c in interpolations] or [STENCIL_REACH[1]]
        self.below = max(r[0] for r in reach) + MARGIN
        self.above = max(r[1] for r in reach) + MARGIN
        mine = self.blocks[self.rank]
        self.split = [ax for ax in range(3) if any(b[ax] != (0, self.n) for b in self.blocks)]
        for ax in self.split:
            for r, b in enumerate(self.blocks):
                thick = b[ax][1] - b[ax][0]
                if thick < max(self.below, self.above):
                    raise ValueError(
                        f"rank {r} holds {thick} grid planes along axis {ax}, fewer than the ghost layer of "
                        f"{max(self.below, self.above)} its particles read (stencil and {MARGIN} cell of "
                        f"displacement): use fewer ranks or numerics.decomposition = 'pencil' for this grid")
        # owner table: the rank of each (axis-0 cell, axis-1 cell, axis-2 cell) block index
        self._cell_block = []
        for ax in range(3):
            starts = sorted({b[ax][0] for b in self.blocks})
            table = np.searchsorted(starts, np.arange(self.n), side="right") - 1
            self._cell_block.append((starts, table))
        self._rank_of = {}
        for r, b in enumerate(self.blocks):
            key = tuple(self._cell_block[ax][0].index(b[ax][0]) for ax in range(3))
            self._rank_of[key] = r
        shape = tuple(len(self._cell_block[ax][0]) for ax in range(3))
        self._rank_table = np.full(shape, -1, dtype=np.int64)
        for key, r in self._rank_of.items():
            self._rank_table[key] = r
        # ghosted array: origin and extent per axis
        self.origin = [mine[ax][0] - self.below if ax in self.split else 0 for ax in range(3)]
        self.extent = [mine[ax][1] - mine[ax][0] + self.below + self.above if ax in self.split else self.n
                       for ax in range(3)]
        self.frame = np.array([self.n, *self.origin], dtype=np.int64)
        self._neighbours = {ax: self._neighbour_ranks(ax) for ax in self.split}
        self._buffer = None
        #: particles this rank has sent to others so far
        self.migrated = 0

    def _neighbour_ranks(self, ax: int) -> tuple[int, int]:
        """Ranks whose blocks lie just below and just above this one along ``ax`` (periodically)."""
        mine = self.blocks[self.rank]
        lo, hi = mine[ax]
        below = above = None
        for r, b in enumerate(self.blocks):
            if any(b[o] != mine[o] for o in range(3) if o != ax):
                continue
            if b[ax][1] % self.n == lo:
                below = r
            if b[ax][0] == hi % self.n:
                above = r
        return below, above

    # ------------------------------------------------------------ ownership
    def owners(self, x: np.ndarray) -> np.ndarray:
        """Rank owning each particle at positions ``x`` (3, n)."""
        return self._owners_of_cells({ax: cells(x[ax], self.inv_dx, self.n) for ax in self.split}, x.shape[1])

    def _owners_of_cells(self, i: dict, count: int) -> np.ndarray:
        """Rank owning each particle from its cells ``i[ax]`` along the split axes."""
        zero = np.zeros(count, dtype=np.int64)
        idx = [self._cell_block[ax][1][i[ax]] if ax in i else zero for ax in range(3)]
        return self._rank_table[idx[0], idx[1], idx[2]]

    def keep_owned(self, cloud) -> None:
        """Drop the particles another rank owns (a cloud placed whole on every rank keeps its share)."""
        mine = self.owners(cloud.x) == self.rank
        if not mine.all():
            cloud.take(~mine)

    def migrate(self, cloud) -> int:
        """Send the particles that left this rank's block to their owners; returns how many left.

        Also refuses (``GhostLayerError``) a step in which a particle went further than ``MARGIN`` cells
        beyond the block: the particles' cells are computed once for both, and one reduction carries the
        worst reach and whether any rank has particles to send.
        """
        i = {ax: cells(cloud.x[ax], self.inv_dx, self.n) for ax in self.split}
        owner = self._owners_of_cells(i, cloud.x.shape[1])
        leaving = owner != self.rank
        count = int(np.count_nonzero(leaving))
        worst, anyone = self.comm.allreduce_max(np.array([self._reach(i), int(count > 0)], dtype=np.int64))
        self._refuse_reach(cloud, int(worst))
        if not anyone:
            return 0
        outgoing = [None] * self.ranks
        if count:
            gone = np.flatnonzero(leaving)
            dest = owner[gone]
            for r in np.unique(dest):
                sel = gone[dest == r]
                outgoing[r] = {k: getattr(cloud, k)[..., sel] for k in cloud.particle_arrays}
        self.migrated += count
        incoming = [p for p in self.comm.alltoall(outgoing) if p is not None]
        cloud.replace(~leaving if count else None, incoming)
        return count

    def halo_ranks(self, x: np.ndarray, width: float) -> list[np.ndarray]:
        """For every rank, a mask of the positions ``x`` (3, m) [m] within ``width`` [m] of its block (periodic
        distance along the split axes; this rank's own entry is all false)."""
        return [self.near(x, r, width) if r != self.rank else np.zeros(x.shape[1], dtype=bool)
                for r in range(self.ranks)]

    def near(self, x: np.ndarray, rank: int, width: float) -> np.ndarray:
        """Mask of the positions ``x`` (3, m) [m] inside ``rank``'s block or within ``width`` [m] of it
        (periodic distance along the split axes)."""
        dx = self.length / self.n
        b = self.blocks[rank]
        near = np.ones(x.shape[1], dtype=bool)
        for ax in self.split:
            lo, hi = b[ax][0] * dx, b[ax][1] * dx
            below = np.mod(lo - x[ax], self.length)   # how far below the block, periodically
            above = np.mod(x[ax] - hi, self.length)   # how far above it
            inside = (x[ax] >= lo) & (x[ax] < hi)
            near &= inside | (np.minimum(below, above) < width)
        return near

    def exchange(self, arrays: dict[str, np.ndarray], masks: list[np.ndarray]) -> dict[str, np.ndarray]:
        """Send ``arrays`` (name -> array, particles on the last axis) of the particles in ``masks[r]`` to each
        rank ``r``; returns what the others sent here, concatenated in rank order (one all-to-all)."""
        outgoing = [({k: a[..., m] for k, a in arrays.items()} if m.any() else None) for m in masks]
        incoming = [p for p in self.comm.alltoall(outgoing) if p is not None]
        if not incoming:
            return {k: a[..., :0] for k, a in arrays.items()}
        return {k: np.concatenate([p[k] for p in incoming], axis=-1) for k in arrays}

    def gathered(self, cloud):
        """The whole cloud on rank 0, ordered by particle id (a copy of ``cloud`` with every rank's particles);
        ``None`` on the other ranks. Collective: every rank calls it."""
        parts = self.comm.gather({k: getattr(cloud, k) for k in cloud.particle_arrays}, root=0)
        if not self.comm.is_root:
            return None
        whole = copy.copy(cloud)
        order = np.argsort(np.concatenate([p["ids"] for p in parts]), kind="stable")
        for k in cloud.particle_arrays:
            setattr(whole, k, np.ascontiguousarray(np.concatenate([p[k] for p in parts], axis=-1)[..., order]))
        return whole

    def check_reach(self, cloud) -> None:
        """Refuse a particle further than ``MARGIN`` (1) cells beyond this rank's block (raises GhostLayerError;
        :meth:`migrate` makes the same check)."""
        self._refuse_reach(cloud, self.reach(cloud.x))

    def reach(self, x: np.ndarray) -> int:
        """The most grid cells any rank's points ``x`` (3, n) [m] stand beyond that rank's block (collective:
        every rank calls it; 0 when all are in their blocks)."""
        i = {ax: cells(x[ax], self.inv_dx, self.n) for ax in self.split}
        return int(self.comm.allreduce_max(self._reach(i)))

    def _reach(self, i: dict) -> int:
        """Largest number of cells a particle of cells ``i[ax]`` stands beyond this rank's block (periodic)."""
        worst = 0
        mine = self.blocks[self.rank]
        for ax, c in i.items():
            lo, hi = mine[ax]
            out = np.minimum((lo - c) % self.n, (c - (hi - 1)) % self.n)
            out[(c >= lo) & (c < hi)] = 0
            if out.size:
                worst = max(worst, int(out.max()))
        return worst

    @staticmethod
    def _refuse_reach(cloud, worst: int) -> None:
        if worst > MARGIN:
            raise GhostLayerError(
                f"a particle of cloud {cloud.name!r} moved {worst} grid cells beyond its rank's block in one fluid "
                f"step; the ghost layer of the velocity field allows {MARGIN}: lower numerics.time_step")

    # ----------------------------------------------------------------- field
    def field(self, velocity: np.ndarray):
        """``(ghosted velocity, frame)``: this rank's block of ``velocity`` (3, n0, n1, n2) with its ghost layers."""
        shape = (velocity.shape[0],) + tuple(self.extent)
        if self._buffer is None or self._buffer.shape != shape:
            self._buffer = np.empty(shape)
        g = self._buffer
        inner = tuple(slice(self.below, self.below + velocity.shape[1 + ax]) if ax in self.split else slice(None)
                      for ax in range(3))
        g[(slice(None),) + inner] = velocity
        done = list(inner)  # extent filled so far along each axis (ghosts of earlier axes included)
        for ax in self.split:
            self._exchange(g, ax, done)
            done[ax] = slice(None)
        return g, self.frame

    def _exchange(self, g: np.ndarray, ax: int, done: list, below: int | None = None,
                  above: int | None = None) -> None:
        """Fill the ghost layers of ``g`` along ``ax`` (``below`` and ``above`` planes; the velocity's by default)
        from the neighbours' edge planes, over the extent ``done`` of the other axes."""
        below = self.below if below is None else below
        above = self.above if above is None else above
        comm = self.comm.comm
        below_rank, above_rank = self._neighbours[ax]
        lo = below
        hi = below + (self.blocks[self.rank][ax][1] - self.blocks[self.rank][ax][0])

        def part(a, b):
            sl = list(done)
            sl[ax] = slice(a, b)
            return (slice(None),) * (g.ndim - 3) + tuple(sl)

        # my top planes become the lower ghost of the rank above; mine come from the rank below
        send = np.ascontiguousarray(g[part(hi - below, hi)])
        recv = np.empty_like(send)
        with self.comm.clock(send.nbytes):
            comm.Sendrecv(send, dest=above_rank, sendtag=10 + ax, recvbuf=recv, source=below_rank,
                          recvtag=10 + ax)
        g[part(0, lo)] = recv
        # my bottom planes become the upper ghost of the rank below
        send = np.ascontiguousarray(g[part(lo, lo + above)])
        recv = np.empty_like(send)
        with self.comm.clock(send.nbytes):
            comm.Sendrecv(send, dest=below_rank, sendtag=20 + ax, recvbuf=recv, source=above_rank,
                          recvtag=20 + ax)
        g[part(hi, hi + above)] = recv

    # ------------------------------------------------------------ cell arrays
    def cell_frame(self, width: int) -> tuple[tuple[int, int, int], np.ndarray]:
        """``(shape, frame)`` of a per-cell array over this rank's block with ``width`` ghost cells on each side
        of each split axis (the whole axis along the others); ``frame`` as the velocity's, for ``_local``."""
        mine = self.blocks[self.rank]
        shape = tuple(mine[ax][1] - mine[ax][0] + 2 * width if ax in self.split else self.n for ax in range(3))
        origin = [mine[ax][0] - width if ax in self.split else 0 for ax in range(3)]
        return shape, np.array([self.n, *origin], dtype=np.int64)

    def sum_ghost_layers(self, h: np.ndarray, below: int, above: int, fill: bool = True) -> None:
        """Add every rank's ghost layers of ``h`` into the grid points or cells they stand for: ``h`` (..., e0,
        e1, e2) over this rank's block with ``below`` and ``above`` ghost planes on each split axis (a
        :meth:`cell_frame` array, ``below = above``, or one shaped as the velocity's ghosted block). Afterwards
        the block's own points hold the sum over the ranks of what they put there (particle counts per cell,
        a force spread from the particles), as one array over the whole grid would; with ``fill`` the ghost
        layers then hold the owners' totals too, else zeros. Collective."""
        lead = (slice(None),) * (h.ndim - 3)
        t = {ax: self.blocks[self.rank][ax][1] - self.blocks[self.rank][ax][0] for ax in self.split}
        comm = self.comm.comm
        for ax in reversed(self.split):  # the later axis first: its ghosts carry the earlier axis's corners
            below_rank, above_rank = self._neighbours[ax]

            def part(a, b, ax=ax):
                sl = [slice(None)] * 3
                sl[ax] = slice(a, b)
                return lead + tuple(sl)

            # my lower ghost planes are the top planes of the rank below; my upper ones its bottom planes
            low, high = part(0, below), part(below + t[ax], below + t[ax] + above)
            into_top, into_bottom = part(t[ax], t[ax] + below), part(below, below + above)
            for send_part, dest, source, into, tag in ((low, below_rank, above_rank, into_top, 30 + ax),
                                                       (high, above_rank, below_rank, into_bottom, 40 + ax)):
                send = np.ascontiguousarray(h[send_part])
                recv = np.empty_like(send)
                with self.comm.clock(send.nbytes):
                    comm.Sendrecv(send, dest=dest, sendtag=tag, recvbuf=recv, source=source, recvtag=tag)
                h[send_part] = 0  # sent: its owner has it now
                h[into] += recv
        if not fill:
            return
        done = [slice(below, below + t[ax]) if ax in self.split else slice(None) for ax in range(3)]
        for ax in self.split:
            self._exchange(h, ax, done, below, above)
            done[ax] = slice(None)

    def interior(self, h: np.ndarray) -> np.ndarray:
        """The block's own points of ``h`` (..., e0, e1, e2), an array shaped as the velocity's ghosted block."""
        t = [self.blocks[self.rank][ax][1] - self.blocks[self.rank][ax][0] for ax in range(3)]
        sl = tuple(slice(self.below, self.below + t[ax]) if ax in self.split else slice(None) for ax in range(3))
        return h[(slice(None),) * (h.ndim - 3) + sl]

    def describe(self) -> str:
        """One-line description: rank count, the axes the particles are split along, and the ghost layer's
        planes below and above.
        """
        axes = ", ".join("xyz"[a] for a in self.split) or "none"
        return (f"{self.ranks} ranks, particles split along {axes}; ghost layer {self.below} below, "
                f"{self.above} above ({MARGIN} cell of displacement per step)")
