"""Distributed transforms on MPI ranks through mpi4py-fft: slab or pencil decomposition.

The same methods as :class:`~stocoll.backend.SerialBackend`, on each rank's
block of the arrays. mpi4py-fft's layouts for the axes ``(0, 1, 2)``:

==========  ==============================  ===================================
layout      physical block (real)           spectral block (half layout)
==========  ==============================  ===================================
slab        axis 0 split over P ranks       axis 1 split over P ranks
pencil      axes 0, 1 split over P1 x P2     axes 1, 2 split over P1 x P2
==========  ==============================  ===================================

Blocks may be uneven (64 planes on 3 ranks: 22, 21, 21). A slab holds at least
one plane per rank (``P <= N``); a pencil ``P1 <= N``, ``P2 <= N/2 + 1``.
``auto`` takes slabs while ``P <= N / 4`` (so a tricubic stencil's ghost layer
never spans more than one neighbour), pencils beyond.

Slabs transform with :class:`~stocoll.backend.slab.SlabTransform` (2-D FFTs of the
planes, one all-to-all, 1-D FFTs along axis 0; its blocks are mpi4py-fft's), pencils
(and ``library = "scipy"``) with mpi4py-fft's ``PFFT``. Every rank's transforms are
single-threaded FFTW ``estimate`` plans (the
same from one process to the next, so a resumed run is bit for bit the same
on the same ranks). Reductions are sums of per-rank partial sums.
"""

from __future__ import annotations

import numpy as np

from ..grid import SpectralGrid
from .slab import SlabTransform

__all__ = ["DistributedBackend", "DecompositionError", "process_grid"]

DECOMPOSITIONS = ("auto", "slab", "pencil")
#: ``auto`` uses slabs while every slab is at least this many planes thick
AUTO_SLAB_MIN_PLANES = 4


class DecompositionError(ValueError):
    """A decomposition that does not fit the grid or the rank count."""


def process_grid(decomposition: str, ranks: int, n: int) -> tuple[int, ...]:
    """The process grid (``(P,)`` for slabs, ``(P1, P2)`` for pencils) of ``ranks`` ranks on an ``n^3`` grid."""
    if decomposition not in DECOMPOSITIONS:
        raise DecompositionError(f"numerics.decomposition = {decomposition!r}: must be one of {DECOMPOSITIONS}")
    if decomposition == "auto":
        decomposition = "slab" if ranks * AUTO_SLAB_MIN_PLANES <= n else "pencil"
    if decomposition == "slab":
        if ranks > n:
            raise DecompositionError(
                f"numerics.decomposition = 'slab' on {ranks} ranks: a {n}^3 grid has only {n} planes "
                f"(at most {n} ranks for slabs; use 'pencil' for up to {n * (n // 2 + 1)})")
        return (ranks,)
    p2 = max(q for q in range(1, int(np.sqrt(ranks)) + 1) if ranks % q == 0)  # the most square grid
    p1 = ranks // p2
    if p1 > n or p2 > n // 2 + 1:
        raise DecompositionError(
            f"numerics.decomposition = 'pencil' on {ranks} ranks: no {p1} x {p2} process grid fits a {n}^3 grid "
            f"(at most {n} x {n // 2 + 1} ranks)")
    return (p1, p2)


def _empty_aligned(shape, dtype) -> np.ndarray:
    """An uninitialised array aligned for FFTW's SIMD plans (pyFFTW: a dependency of stocoll)."""
    import pyfftw

    return pyfftw.empty_aligned(shape, dtype=dtype)


def _each(transform, a: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``transform`` applied to one 3-D field or to each of a stack of them."""
    if a.ndim == 3:
        transform(a, out)
    else:
        for i in range(a.shape[0]):
            transform(a[i], out[i])
    return out


class DistributedBackend:
    """Transforms and reductions of one rank's blocks of distributed fields.

    Parameters
    ----------
    grid : SpectralGrid
        The whole grid; the attribute ``grid`` is this rank's block of it.
    comm : stocoll.parallel.MPIComm
    decomposition : {"auto", "slab", "pencil"}
    library : {"fftw", "scipy"}
        Serial transforms inside mpi4py-fft (``scipy`` maps to its ``scipy`` backend).
    """

    def __init__(self, grid: SpectralGrid, comm, decomposition: str = "auto", library: str = "fftw",
                 planner: str = "estimate"):
        self.comm = comm
        self.whole = grid.whole
        self.library = library
        self.process_grid = process_grid(decomposition, comm.size, grid.n)
        self.decomposition = "slab" if len(self.process_grid) == 1 else "pencil"
        n = grid.n
        if self.decomposition == "slab" and library == "fftw":
            # our slab transform: 2-D FFTs of the planes, one exchange, 1-D FFTs (measured 20-35 % faster)
            self.fft = SlabTransform(comm.comm, n, clock=comm.clock, planner=planner)
        else:
            from mpi4py_fft import PFFT

            kw = {"planner_effort": f"FFTW_{planner.upper()}"} if library == "fftw" else {}
            self.fft = PFFT(comm.comm, (n, n, n), axes=(0, 1, 2), dtype=np.float64, grid=self.process_grid,
                            backend="fftw" if library == "fftw" else "scipy", **kw)
        phys = self.fft.local_slice(False)
        spec = self.fft.local_slice(True)
        self.grid = grid.local([(s.start, s.stop) for s in spec], [(s.start, s.stop) for s in phys])
        self.threads = 1
        self.parallelism = "components"
        self.planner = planner
        self.transforms = 0
        self.slabs = [slice(None)]
        self._scratch = [self.empty_spectral()]
        # every rank's blocks, for gathers in global order
        self.physical_blocks = comm.allgather(self.grid.physical_block)
        self.spectral_blocks = comm.allgather(self.grid.spectral_block)

    # ------------------------------------------------------------------ arrays
    def empty_physical(self, *lead: int) -> np.ndarray:
        """Uninitialised float64 array, SIMD-aligned: this rank's block of ``(*lead, N, N, N)``."""
        return _empty_aligned(tuple(lead) + self.grid.local_physical_shape, np.float64)

    def empty_spectral(self, *lead: int) -> np.ndarray:
        """Uninitialised complex128 array, SIMD-aligned: this rank's block of ``(*lead, N, N, N//2+1)``."""
        return _empty_aligned(tuple(lead) + self.grid.local_spectral_shape, np.complex128)

    def zeros_spectral(self, *lead: int) -> np.ndarray:
        """Zeroed complex128 array: this rank's block of ``(*lead, N, N, N//2+1)``."""
        return np.zeros(tuple(lead) + self.grid.local_spectral_shape, dtype=np.complex128)

    def scratch(self, worker: int = 0) -> np.ndarray:
        """The rank's spectral scratch array (its block of ``(N, N, N//2+1)``); the one worker is ``0``."""
        return self._scratch[worker]

    # ------------------------------------------------------------- parallelism
    def map(self, fn, items: int) -> None:
        """Run ``fn(0, item)`` for ``item`` in ``range(items)``, in order: one worker per rank."""
        for i in range(items):
            fn(0, i)

    map_transforms = map

    def inverse_built(self, build, outs) -> None:
        """Inverse transforms of spectral fields built on the fly: ``build(i, slice(None), scratch)`` writes this
        rank's block of field ``i`` into the scratch array, which is then transformed into ``outs[i]``."""
        scratch, whole = self._scratch[0], slice(None)
        for i, out in enumerate(outs):
            build(i, whole, scratch)
            self.inverse_one(scratch, out, 0)

    def map_slabs(self, fn) -> None:
        """Run ``fn(0, slice(None))`` once: the rank's whole block is one slab."""
        fn(0, slice(None))

    # -------------------------------------------------------------- transforms
    def forward_one(self, r: np.ndarray, c: np.ndarray, worker: int = 0) -> None:
        """Unnormalised real-to-complex transform of one field's block ``r`` into ``c`` (collective)."""
        self.transforms += 1
        self.fft.forward(r, c, normalize=False)

    def inverse_one(self, c: np.ndarray, r: np.ndarray, worker: int = 0) -> None:
        """Unnormalised complex-to-real transform of one field's block ``c`` into ``r`` (collective)."""
        self.transforms += 1
        self.fft.backward(c, r, normalize=False)

    def forward(self, phys: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Forward transforms of ``(m, ...)`` fields (or one field), one after the other."""
        return _each(self.forward_one, phys, out)

    def inverse(self, spec: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Inverse transforms of ``(m, ...)`` fields (or one field); may overwrite ``spec``."""
        return _each(self.inverse_one, spec, out)

    def export_wisdom(self) -> bytes:
        """Empty bytes: the ranks' ``estimate`` plans need no wisdom to be reproduced."""
        return b""

    # -------------------------------------------------------------- reductions
    def global_sum(self, a: np.ndarray) -> float:
        """Sum over the whole field: the sum over ranks of each block's sum, on every rank."""
        return float(self.comm.allreduce_sum(float(np.sum(a))))

    def global_max(self, a: np.ndarray) -> float:
        """Maximum over the whole field, on every rank (an empty block counts as ``-inf``)."""
        local = float(np.max(a)) if np.size(a) else -np.inf
        return float(self.comm.allreduce_max(local))

    def sum_over_ranks(self, a: np.ndarray) -> np.ndarray:
        """Element-wise sum over ranks of per-rank partial arrays (a spectrum, histogram counts), on every rank."""
        return self.comm.allreduce_sum(np.asarray(a))

    # ------------------------------------------------------ whole-grid work
    def enforce_hermitian(self, c: np.ndarray) -> None:
        """Make the ``n_z = 0`` and Nyquist planes Hermitian, in place, on this rank's block.

        :meth:`stocoll.grid.SpectralGrid.enforce_hermitian` on blocks: the two planes are gathered (``3 N^2`` values).
        """
        whole = self.whole
        (a0, b0), (a1, b1), (a2, b2) = self.grid.spectral_block
        mi, mj = whole.hermitian_mirror
        lead = c.shape[:-3]
        for plane in (0, whole.n // 2):
            mine = c[..., plane - a2] if a2 <= plane < b2 else None
            pieces = self.comm.allgather(None if mine is None else (a0, b0, a1, b1, mine.copy()))
            if mine is None:
                continue
            full = np.zeros(lead + (whole.n, whole.n), dtype=c.dtype)
            for p in pieces:
                if p is not None:
                    full[..., p[0]:p[1], p[2]:p[3]] = p[4]
            mirror = full[..., mi, mj][..., a0:b0, a1:b1]
            mine[...] = 0.5 * (mine + np.conj(mirror))

    def sublattice(self, field: np.ndarray, stride: int) -> np.ndarray:
        """Every ``stride``-th grid point of the whole field, in global C order, on every rank."""
        (a0, _), (a1, _), (a2, _) = self.grid.physical_block
        first = [(-a) % stride for a in (a0, a1, a2)]
        part = field[:, first[0]::stride, first[1]::stride, first[2]::stride]
        origin = tuple((a + f) // stride for a, f in zip((a0, a1, a2), first))
        pieces = self.comm.allgather((origin, part.copy()))
        m = len(range(0, self.whole.n, stride))
        out = np.empty((field.shape[0], m, m, m))
        for (o0, o1, o2), p in pieces:
            out[:, o0:o0 + p.shape[1], o1:o1 + p.shape[2], o2:o2 + p.shape[3]] = p
        return out.reshape(field.shape[0], -1)

    def _gather(self, local: np.ndarray, blocks, shape, root: int | None) -> np.ndarray | None:
        lead = local.shape[:-3]
        pieces = self.comm.gather(local, root=0) if root is not None else self.comm.allgather(local)
        if pieces is None:
            return None
        out = np.empty(lead + tuple(shape), dtype=local.dtype)
        for blk, p in zip(blocks, pieces):
            out[(Ellipsis,) + tuple(slice(a, b) for a, b in blk)] = p
        return out

    def gather_physical(self, field: np.ndarray) -> np.ndarray | None:
        """The whole physical field on rank 0 (``None`` elsewhere)."""
        return self._gather(field, self.physical_blocks, self.whole.physical_shape, 0)

    def gather_spectral(self, c: np.ndarray) -> np.ndarray | None:
        """The whole spectral field in global order on rank 0 (``None`` elsewhere)."""
        return self._gather(c, self.spectral_blocks, self.whole.spectral_shape, 0)

    def scatter_spectral(self, c_global: np.ndarray | None) -> np.ndarray:
        """This rank's block of a whole spectral field held by rank 0."""
        blocks = self.spectral_blocks
        if self.comm.is_root:
            parts = [np.ascontiguousarray(c_global[(Ellipsis,) + tuple(slice(a, b) for a, b in blk)])
                     for blk in blocks]
        else:
            parts = None
        return self.comm.comm.scatter(parts, root=0)

    def describe(self) -> str:
        """One-line description: decomposition, process grid and FFT library."""
        layout = "x".join(map(str, self.process_grid))
        engine = "slab transform" if isinstance(self.fft, SlabTransform) else "mpi4py-fft"
        return (f"{engine}, {self.decomposition} ({layout} ranks), {self.library} estimate plans, "
                f"one thread per rank")

    def close(self) -> None:
        """Nothing to release (the mpi4py-fft plans go with the object)."""
