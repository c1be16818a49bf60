"""The slab transform of a real ``N^3`` field on ``P`` MPI ranks: 2-D transforms, one all-to-all, 1-D transforms.

Physical block: planes ``[a_r, b_r)`` of axis 0 on rank ``r``; spectral block (half layout ``(N, N, N//2+1)``):
rows ``[c_r, d_r)`` of axis 1. The split is mpi4py-fft's (the first ``N mod P`` ranks one plane more), so the
blocks are those of its slab layout. Forward, unnormalised:

1. ``t = rfft2(u)`` over axes 1, 2 of the rank's planes: ``(b - a, N, N//2+1)``;
2. all-to-all: rank ``q`` receives ``t[:, c_q:d_q, :]`` of every rank, which lands as the contiguous
   rows ``[a_r, b_r)`` of its spectral block;
3. ``fft`` along axis 0, in place.

Inverse: the same steps backwards (``ifft`` along axis 0, the all-to-all back, ``irfft2``). One transform
moves each value through memory four times (two FFTW passes, the pack and the exchange), against
mpi4py-fft's one 1-D transform per axis, two exchanges for pencils and a copy into and out of its own arrays.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SlabTransform", "slab_ranges"]


def slab_ranges(n: int, ranks: int) -> list[tuple[int, int]]:
    """``[(a_r, b_r)]``: ``n`` planes over ``ranks``, the first ``n % ranks`` ranks one more (mpi4py-fft's)."""
    size, extra = divmod(n, ranks)
    out, a = [], 0
    for r in range(ranks):
        b = a + size + (1 if r < extra else 0)
        out.append((a, b))
        a = b
    return out


class SlabTransform:
    """Unnormalised real-to-complex transforms of an ``n^3`` field split in slabs over ``comm`` (an mpi4py
    communicator); ``forward(u, c)`` and ``backward(c, u)`` on this rank's blocks, with FFTW ``estimate`` plans.
    ``clock`` (a :class:`stocoll.parallel.CommClock`, optional) times the all-to-alls; ``planner``
    (``"estimate"``, ``"measure"``, ``"patient"``) is FFTW's planning effort.

    The plans assume SIMD-aligned arrays (``pyfftw.simd_alignment``; FFTW's unaligned plans were measured
    1.4-2x slower here): the backend's arrays are aligned, and an unaligned argument goes through an aligned
    copy."""

    def __init__(self, comm, n: int, clock=None, planner: str = "estimate"):
        import pyfftw
        from mpi4py import MPI

        self.comm = comm
        self.n = n
        self.m = n // 2 + 1
        if clock is None:
            from ..parallel import CommClock
            clock = CommClock()
        self.clock = clock
        p, r = comm.Get_size(), comm.Get_rank()
        self.planes = slab_ranges(n, p)      # physical: axis 0
        self.rows = slab_ranges(n, p)        # spectral: axis 1
        (a, b), (c, d) = self.planes[r], self.rows[r]
        self.physical_shape = (b - a, n, n)
        self.spectral_shape = (n, d - c, self.m)
        flags = (f"FFTW_{planner.upper()}",)
        self._alignment = pyfftw.simd_alignment
        self._is_aligned = pyfftw.is_n_byte_aligned
        self._u = pyfftw.empty_aligned(self.physical_shape, dtype=np.float64)
        self._t = pyfftw.empty_aligned((b - a, n, self.m), dtype=complex)   # rfft2 of the planes
        self._c = pyfftw.empty_aligned(self.spectral_shape, dtype=complex)
        self._w = pyfftw.empty_aligned(self.spectral_shape, dtype=complex)  # inverse: after the 1-D transforms
        self._r2c = pyfftw.FFTW(self._u, self._t, axes=(1, 2), direction="FFTW_FORWARD", flags=flags, threads=1)
        self._c2r = pyfftw.FFTW(self._t, self._u, axes=(1, 2), direction="FFTW_BACKWARD", flags=flags, threads=1)
        self._fwd0 = pyfftw.FFTW(self._c, self._c, axes=(0,), direction="FFTW_FORWARD", flags=flags, threads=1)
        self._bwd0 = pyfftw.FFTW(self._c, self._w, axes=(0,), direction="FFTW_BACKWARD", flags=flags, threads=1)
        # exchange counts and offsets (complex values): forward sends t[:, c_q:d_q] to q, receives rows a_q:b_q
        nr, mine = b - a, d - c
        self._send_counts = [nr * (dq - cq) * self.m for cq, dq in self.rows]
        self._recv_counts = [(bq - aq) * mine * self.m for aq, bq in self.planes]
        self._send_offsets = np.concatenate([[0], np.cumsum(self._send_counts)[:-1]]).tolist()
        self._recv_offsets = [aq * mine * self.m for aq, _ in self.planes]
        self._pack = np.empty(nr * n * self.m, complex)
        # bytes this rank sends to the others per exchange (16 per complex value; its own share stays)
        self._sent_bytes = 16 * (sum(self._send_counts) - self._send_counts[r])
        self._type = MPI.DOUBLE_COMPLEX

    def local_slice(self, spectral: bool) -> tuple[slice, slice, slice]:
        """This rank's part of the global array: spectral (half layout) or physical."""
        r = self.comm.Get_rank()
        if spectral:
            c, d = self.rows[r]
            return (slice(0, self.n), slice(c, d), slice(0, self.m))
        a, b = self.planes[r]
        return (slice(a, b), slice(0, self.n), slice(0, self.n))

    def forward(self, u: np.ndarray, c: np.ndarray, normalize: bool = False) -> np.ndarray:
        """``c = FFT(u)`` over the three axes, unnormalised (``normalize`` must be False; it names the call
        of mpi4py-fft this replaces)."""
        assert not normalize
        self._r2c.update_arrays(self._aligned(u, self._u), self._t)
        self._r2c.execute()
        t, pack = self._t, self._pack
        for (cq, dq), off, cnt in zip(self.rows, self._send_offsets, self._send_counts):
            pack[off:off + cnt].reshape(t.shape[0], dq - cq, self.m)[...] = t[:, cq:dq, :]
        cc = c if self._is_aligned(c, self._alignment) else self._c
        with self.clock(self._sent_bytes):
            self.comm.Alltoallv([pack, (self._send_counts, self._send_offsets), self._type],
                                [cc.reshape(-1), (self._recv_counts, self._recv_offsets), self._type])
        self._fwd0.update_arrays(cc, cc)
        self._fwd0.execute()
        if cc is not c:
            c[...] = cc
        return c

    def _aligned(self, a: np.ndarray, buffer: np.ndarray) -> np.ndarray:
        """``a`` if it is SIMD-aligned, else ``buffer`` holding a copy of it."""
        if self._is_aligned(a, self._alignment):
            return a
        buffer[...] = a
        return buffer

    def backward(self, c: np.ndarray, u: np.ndarray, normalize: bool = False) -> np.ndarray:
        """``u = IFFT(c)`` over the three axes, unnormalised (``c`` is kept)."""
        assert not normalize
        w = self._w
        self._bwd0.update_arrays(self._aligned(c, self._c), w)
        self._bwd0.execute()
        pack, t = self._pack, self._t
        with self.clock(self._sent_bytes):
            self.comm.Alltoallv([w.reshape(-1), (self._recv_counts, self._recv_offsets), self._type],
                                [pack, (self._send_counts, self._send_offsets), self._type])
        for (cq, dq), off, cnt in zip(self.rows, self._send_offsets, self._send_counts):
            t[:, cq:dq, :] = pack[off:off + cnt].reshape(t.shape[0], dq - cq, self.m)
        uu = u if self._is_aligned(u, self._alignment) else self._u
        self._c2r.update_arrays(t, uu)
        self._c2r.execute()
        if uu is not u:
            u[...] = uu
        return u
