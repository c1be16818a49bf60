"""Serial FFT backends: FFTW through pyFFTW (default) and scipy.fft.

Conventions (see :mod:`stocoll.grid`): ``forward`` is the unnormalised
real-to-complex transform ``sum_x u(x) exp(-i k.x)``; ``inverse`` is the
unnormalised complex-to-real sum ``sum_k c(k) exp(i k.x)``. The solver folds
the ``1/N^3`` into its kernels so no transform pays an extra pass for it.

``inverse`` may overwrite its input (FFTW's complex-to-real transforms do):
callers pass scratch arrays only.
"""

from __future__ import annotations

import os
from typing import Callable

import numpy as np

from ..grid import SpectralGrid

FFT_LIBRARIES = ("fftw", "scipy")
PLANNERS = ("estimate", "measure", "patient")


class SerialBackend:
    """Single-process transforms and reductions on full fields.

    Parameters
    ----------
    grid : SpectralGrid
    library : {"fftw", "scipy"}
        ``fftw`` uses pyFFTW plans on aligned buffers; ``scipy`` uses
        ``scipy.fft`` with ``workers=threads``.
    threads : int
        Threads for the transforms (>= 1).
    planner : {"estimate", "measure", "patient"}
        FFTW planning effort. ``estimate`` plans are deterministic from one
        process to the next; ``measure`` and ``patient`` time candidate
        algorithms, so a restarted run reuses the saved wisdom
        (:meth:`export_wisdom`) to get the same plan and bitwise-identical
        results.
    """

    def __init__(self, grid: SpectralGrid, library: str = "fftw", threads: int = 1,
                 planner: str = "estimate", wisdom: bytes | None = None):
        if library not in FFT_LIBRARIES:
            raise ValueError(f"fft library = {library!r}: must be one of {FFT_LIBRARIES}")
        if planner not in PLANNERS:
            raise ValueError(f"fft planner = {planner!r}: must be one of {PLANNERS}")
        if threads < 1:
            raise ValueError(f"threads = {threads!r}: must be >= 1")
        self.grid = grid
        self.library = library
        self.threads = int(threads)
        self.planner = planner
        self.transforms = 0  # count of 3-D transforms executed, for cost accounting
        if library == "fftw":
            self._setup_fftw(wisdom)
        else:
            import scipy.fft as sfft

            self._sfft = sfft

    # ------------------------------------------------------------------ arrays
    def empty_physical(self, *lead: int) -> np.ndarray:
        """Aligned float64 array of shape ``(*lead, N, N, N)``."""
        return self._empty(tuple(lead) + self.grid.physical_shape, np.float64)

    def empty_spectral(self, *lead: int) -> np.ndarray:
        """Aligned complex128 array of shape ``(*lead, N, N, N//2+1)``."""
        return self._empty(tuple(lead) + self.grid.spectral_shape, np.complex128)

    def zeros_spectral(self, *lead: int) -> np.ndarray:
        a = self.empty_spectral(*lead)
        a[...] = 0
        return a

    def _empty(self, shape, dtype):
        if self.library == "fftw":
            import pyfftw

            return pyfftw.empty_aligned(shape, dtype=dtype)
        return np.empty(shape, dtype=dtype)

    # -------------------------------------------------------------- transforms
    def _setup_fftw(self, wisdom):
        import pyfftw

        self._pyfftw = pyfftw
        if wisdom:
            pyfftw.import_wisdom(_wisdom_from_bytes(wisdom))
        flags = {"estimate": "FFTW_ESTIMATE", "measure": "FFTW_MEASURE", "patient": "FFTW_PATIENT"}[self.planner]
        r = pyfftw.empty_aligned(self.grid.physical_shape, dtype=np.float64)
        c = pyfftw.empty_aligned(self.grid.spectral_shape, dtype=np.complex128)
        self._fwd = pyfftw.FFTW(r, c, axes=(0, 1, 2), direction="FFTW_FORWARD",
                                flags=(flags,), threads=self.threads)
        self._inv = pyfftw.FFTW(c, r, axes=(0, 1, 2), direction="FFTW_BACKWARD",
                                flags=(flags, "FFTW_DESTROY_INPUT"), threads=self.threads)

    def forward(self, phys: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Real-to-complex transform of each ``(N, N, N)`` field in ``phys`` into ``out``."""
        self._each(phys, out, self._forward_one)
        return out

    def inverse(self, spec: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Complex-to-real transform of each half-layout field; may overwrite ``spec``."""
        self._each(spec, out, self._inverse_one)
        return out

    def _each(self, a, b, one: Callable):
        if a.ndim == 3:
            one(a, b)
        else:
            for i in range(a.shape[0]):
                self._each(a[i], b[i], one)

    def _forward_one(self, r, c):
        self.transforms += 1
        if self.library == "fftw":
            self._fwd.update_arrays(r, c)
            self._fwd.execute()
        else:
            c[...] = self._sfft.rfftn(r, workers=self.threads)

    def _inverse_one(self, c, r):
        self.transforms += 1
        if self.library == "fftw":
            self._inv.update_arrays(c, r)
            self._inv.execute()
        else:
            n = self.grid.n
            # scipy's inverse is normalised by 1/N^3: undo it to keep the convention
            r[...] = self._sfft.irfftn(c, s=self.grid.physical_shape, workers=self.threads, norm="forward")
            del n

    def export_wisdom(self) -> bytes:
        """FFTW wisdom as bytes (empty for scipy), to store beside a checkpoint."""
        if self.library != "fftw":
            return b""
        return _wisdom_to_bytes(self._pyfftw.export_wisdom())

    # -------------------------------------------------------------- reductions
    @staticmethod
    def global_sum(a: np.ndarray) -> float:
        """Sum over the whole field. numpy's pairwise sum: independent of thread count."""
        return float(np.sum(a))

    @staticmethod
    def global_max(a: np.ndarray) -> float:
        return float(np.max(a))

    def describe(self) -> str:
        return f"{self.library} ({self.planner} plans, {self.threads} thread{'s' if self.threads > 1 else ''})"


def _wisdom_to_bytes(w: tuple[bytes, bytes, bytes]) -> bytes:
    return b"\x00\x01\x02".join(w)


def _wisdom_from_bytes(b: bytes) -> tuple[bytes, bytes, bytes]:
    parts = tuple(b.split(b"\x00\x01\x02"))
    if len(parts) != 3:
        raise ValueError("corrupt FFTW wisdom in checkpoint")
    return parts  # type: ignore[return-value]


def make_backend(grid: SpectralGrid, library: str = "fftw", threads: int | None = None,
                 planner: str = "estimate", wisdom: bytes | None = None) -> SerialBackend:
    """Build the serial backend; ``threads=None`` uses all cores."""
    if threads is None:
        threads = os.cpu_count() or 1
    return SerialBackend(grid, library=library, threads=threads, planner=planner, wisdom=wisdom)
