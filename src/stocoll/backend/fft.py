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
from concurrent.futures import ThreadPoolExecutor
from typing import Callable

import numpy as np

from ..grid import SpectralGrid

FFT_LIBRARIES = ("fftw", "scipy")
PLANNERS = ("estimate", "measure", "patient")
PARALLELISMS = ("auto", "components", "transform")
#: above this grid size ``auto`` parallelises inside each transform: the fields no longer fit in
#: cache, two single-threaded transforms compete for memory bandwidth, and an odd number of
#: components leaves a worker idle (measured here at 128^3: 124 ms against ~85 ms per LES right-hand side)
AUTO_COMPONENTS_MAX_N = 96


class SerialBackend:
    """Single-process transforms, task parallelism and reductions on full fields.

    Parallelism is over independent work, not inside one transform: each of
    ``threads`` workers owns single-threaded FFT plans and a scratch array, and
    :meth:`map` hands it whole components (or slabs of the first grid index).
    Measured here at 64^3 on 2 cores, this ran a Smagorinsky right-hand side in
    8.3 ms against 10.4 ms for 2-thread FFTW plans interleaved with parallel
    Numba kernels, which pay a thread hand-off in every call. As every
    transform is done by one thread with the same plan whatever the thread
    count, results do not depend on it.

    Parameters
    ----------
    grid : SpectralGrid
    library : {"fftw", "scipy"}
        ``fftw`` uses pyFFTW plans on aligned buffers; ``scipy`` uses ``scipy.fft``.
    threads : int
        Workers (>= 1).
    parallelism : {"auto", "components", "transform"}
        ``components``: each worker transforms whole fields with a one-thread
        plan; ``transform``: one field at a time with a ``threads``-thread
        plan (kernels still run on slabs in the workers); ``auto`` picks
        ``components`` up to ``N = 96``.
    planner : {"estimate", "measure", "patient"}
        FFTW planning effort. ``estimate`` plans are the same from one process
        to the next; ``measure`` and ``patient`` time candidate algorithms, so a
        restarted run imports the saved wisdom (:meth:`export_wisdom`) to get
        the same plan and bitwise-identical results.
    """

    def __init__(self, grid: SpectralGrid, library: str = "fftw", threads: int = 1,
                 planner: str = "estimate", wisdom: bytes | None = None, parallelism: str = "auto"):
        if parallelism not in PARALLELISMS:
            raise ValueError(f"fft parallelism = {parallelism!r}: must be one of {PARALLELISMS}")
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
        n = grid.n
        if parallelism == "auto":
            parallelism = "components" if n <= AUTO_COMPONENTS_MAX_N else "transform"
        self.parallelism = parallelism if self.threads > 1 else "components"
        edges = np.linspace(0, n, self.threads + 1).round().astype(int)
        #: one slab of the first grid index per worker
        self.slabs = [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]
        # workers 1.. run in the pool, worker 0 in the calling thread
        self._pool = ThreadPoolExecutor(self.threads - 1, thread_name_prefix="stocoll") if self.threads > 1 else None
        if library == "fftw":
            self._setup_fftw(wisdom)
        else:
            import scipy.fft as sfft

            self._sfft = sfft
        self._plan_workers = self.threads if self.parallelism == "transform" else 1
        self._scratch = [self.empty_spectral() for _ in range(self.threads)]

    # ------------------------------------------------------------------ arrays
    def empty_physical(self, *lead: int) -> np.ndarray:
        """Aligned float64 array of shape ``(*lead, N, N, N)``."""
        return self._empty(tuple(lead) + self.grid.physical_shape, np.float64)

    def empty_spectral(self, *lead: int) -> np.ndarray:
        """Aligned complex128 array of shape ``(*lead, N, N, N//2+1)``."""
        return self._empty(tuple(lead) + self.grid.spectral_shape, np.complex128)

    def zeros_spectral(self, *lead: int) -> np.ndarray:
        """Zeroed aligned complex128 array of shape ``(*lead, N, N, N//2+1)``."""
        a = self.empty_spectral(*lead)
        a[...] = 0
        return a

    def scratch(self, worker: int = 0) -> np.ndarray:
        """The worker's own spectral scratch array (N, N, N//2+1)."""
        return self._scratch[worker]

    def _empty(self, shape, dtype):
        if self.library == "fftw":
            import pyfftw

            return pyfftw.empty_aligned(shape, dtype=dtype)
        return np.empty(shape, dtype=dtype)

    # ------------------------------------------------------------- parallelism
    def map(self, fn: Callable[[int, int], None], items: int) -> None:
        """Run ``fn(worker, item)`` for ``item`` in ``range(items)``, items dealt round-robin.

        Worker ``w`` does items ``w, w + threads, ...`` in order; ``fn`` must
        release the GIL for the work to overlap (Numba ``nogil`` kernels and FFT
        executions do).
        """
        if self._pool is None or items <= 1:
            for i in range(items):
                fn(0, i)
            return

        def run(w):
            for i in range(w, items, self.threads):
                fn(w, i)

        # worker 0's share runs in the calling thread: one hand-off fewer per call, and no thread sleeps
        # while the others work
        futures = [self._pool.submit(run, w) for w in range(1, min(self.threads, items))]
        try:
            run(0)
        finally:
            for f in futures:
                f.result()

    def map_transforms(self, fn: Callable[[int, int], None], items: int) -> None:
        """Like :meth:`map` for work made of transforms: sequential on worker 0 in ``transform`` mode."""
        if self.parallelism == "transform":
            for i in range(items):
                fn(0, i)
        else:
            self.map(fn, items)

    def map_slabs(self, fn: Callable[[int, slice], None]) -> None:
        """Run ``fn(worker, slab)`` once per worker, slabs partitioning the first grid index."""
        self.map(lambda w, i: fn(w, self.slabs[i]), len(self.slabs))

    def inverse_built(self, build: Callable[[int, slice, np.ndarray], None], outs) -> None:
        """Inverse transforms of spectral fields built on the fly: field ``i`` into ``outs[i]`` (N, N, N).

        ``build(i, slab, scratch)`` writes the planes ``slab`` of the first index of field ``i`` into
        ``scratch[slab]``. In ``components`` mode a worker builds a whole field in its own scratch and
        transforms it; in ``transform`` mode the workers build each field's slabs together, then one
        many-threaded plan transforms it. Either way the built values are the same.
        """
        if self.parallelism == "transform":
            scratch = self._scratch[0]
            for i, out in enumerate(outs):
                self.map_slabs(lambda w, sl: build(i, sl, scratch))
                self.inverse_one(scratch, out, 0)
            return
        whole = slice(None)

        def task(w, i):
            scratch = self._scratch[w]
            build(i, whole, scratch)
            self.inverse_one(scratch, outs[i], w)

        self.map(task, len(outs))

    # -------------------------------------------------------------- transforms
    def _setup_fftw(self, wisdom):
        import pyfftw

        self._pyfftw = pyfftw
        if wisdom:
            pyfftw.import_wisdom(_wisdom_from_bytes(wisdom))
        flags = {"estimate": "FFTW_ESTIMATE", "measure": "FFTW_MEASURE", "patient": "FFTW_PATIENT"}[self.planner]
        self._fwd, self._inv = [], []
        plan_threads = self.threads if self.parallelism == "transform" else 1
        for _ in range(1 if self.parallelism == "transform" else self.threads):
            r = pyfftw.empty_aligned(self.grid.physical_shape, dtype=np.float64)
            c = pyfftw.empty_aligned(self.grid.spectral_shape, dtype=np.complex128)
            self._fwd.append(pyfftw.FFTW(r, c, axes=(0, 1, 2), direction="FFTW_FORWARD", flags=(flags,),
                                         threads=plan_threads))
            self._inv.append(pyfftw.FFTW(c, r, axes=(0, 1, 2), direction="FFTW_BACKWARD",
                                         flags=(flags, "FFTW_DESTROY_INPUT"), threads=plan_threads))

    def forward_one(self, r: np.ndarray, c: np.ndarray, worker: int = 0) -> None:
        """Real-to-complex transform of one (N, N, N) field into ``c``, on worker ``worker``'s plan."""
        self.transforms += 1
        if self.library == "fftw":
            p = self._fwd[worker]
            p.update_arrays(r, c)
            p.execute()
        else:
            c[...] = self._sfft.rfftn(r, workers=self._plan_workers)

    def inverse_one(self, c: np.ndarray, r: np.ndarray, worker: int = 0) -> None:
        """Complex-to-real transform of one half-layout field; may overwrite ``c``."""
        self.transforms += 1
        if self.library == "fftw":
            p = self._inv[worker]
            p.update_arrays(c, r)
            p.execute()
        else:
            # norm="forward" puts 1/N^3 on the forward transform: the inverse is then unnormalised
            r[...] = self._sfft.irfftn(c, s=self.grid.physical_shape, workers=self._plan_workers, norm="forward")

    def forward(self, phys: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Forward transforms of ``(m, N, N, N)`` (or one field), components spread over the workers."""
        if phys.ndim == 3:
            self.forward_one(phys, out)
        else:
            self.map_transforms(lambda w, i: self.forward_one(phys[i], out[i], w), phys.shape[0])
        return out

    def inverse(self, spec: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Inverse transforms of ``(m, N, N, Nh)`` (or one field); may overwrite ``spec``."""
        if spec.ndim == 3:
            self.inverse_one(spec, out)
        else:
            self.map_transforms(lambda w, i: self.inverse_one(spec[i], out[i], w), spec.shape[0])
        return out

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
        """Maximum over the whole field."""
        return float(np.max(a))

    @staticmethod
    def sum_over_ranks(a: np.ndarray) -> np.ndarray:
        """Element-wise sum of per-rank partial arrays (a spectrum, histogram counts): here the array itself."""
        return a

    # ------------------------------------------------------ whole-grid work
    def enforce_hermitian(self, c: np.ndarray) -> None:
        """Make the ``n_z = 0`` and Nyquist planes Hermitian, in place.

        See :meth:`stocoll.grid.SpectralGrid.enforce_hermitian`.
        """
        self.grid.enforce_hermitian(c)

    @staticmethod
    def sublattice(field: np.ndarray, stride: int) -> np.ndarray:
        """Every ``stride``-th grid point per direction of a physical field ``(m, N, N, N)``, as ``(m, points)``.

        Points in global C order, the same on every rank count.
        """
        return field[:, ::stride, ::stride, ::stride].reshape(field.shape[0], -1)

    @staticmethod
    def gather_physical(field: np.ndarray) -> np.ndarray:
        """The whole physical field (here: the field itself)."""
        return field

    @staticmethod
    def gather_spectral(c: np.ndarray) -> np.ndarray:
        """The whole spectral field in global order (here: the field itself)."""
        return c

    def scatter_spectral(self, c_global: np.ndarray) -> np.ndarray:
        """This rank's block of a whole spectral field (here: the field itself)."""
        return c_global

    def describe(self) -> str:
        """One-line description: FFT library, planner, worker count and how the workers share the transforms."""
        how = "one thread per transform" if self.parallelism == "components" else "threads inside each transform"
        return f"{self.library} ({self.planner} plans, {self.threads} worker{'s' if self.threads > 1 else ''}, {how})"

    def close(self) -> None:
        """Shut the worker thread pool down (waiting for running work); the backend is not used afterwards."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None


def _wisdom_to_bytes(w: tuple[bytes, bytes, bytes]) -> bytes:
    return b"\x00\x01\x02".join(w)


def _wisdom_from_bytes(b: bytes) -> tuple[bytes, bytes, bytes]:
    parts = tuple(b.split(b"\x00\x01\x02"))
    if len(parts) != 3:
        raise ValueError("corrupt FFTW wisdom in checkpoint")
    return parts  # type: ignore[return-value]


def make_backend(grid: SpectralGrid, library: str = "fftw", threads: int | None = None,
                 planner: str = "estimate", wisdom: bytes | None = None, parallelism: str = "auto") -> SerialBackend:
    """Build the serial backend; ``threads=None`` uses all cores."""
    if threads is None:
        threads = os.cpu_count() or 1
    return SerialBackend(grid, library=library, threads=threads, planner=planner, wisdom=wisdom,
                         parallelism=parallelism)
