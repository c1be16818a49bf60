"""The machine's limits, measured in the same run as a benchmark, so its figures are ratios.

- :func:`triad_bandwidth`: the STREAM triad ``a = b + s c`` over arrays far
  larger than the caches, all threads (Numba ``prange``): sustained memory
  bandwidth [bytes/s], counting 3 arrays x 8 bytes per element (write
  allocation not counted, as STREAM does).
- :func:`fft_time`: one forward and one inverse 3-D real FFT of ``N^3``
  (FFTW, measured plans), averaged [s].
- :func:`particle_roofline`: particle updates per second if each moved only
  the state it must read and write once (:data:`UPDATE_BYTES`) at the triad
  bandwidth.
"""

from __future__ import annotations

import time

import numba
import numpy as np
from numba import njit, prange

#: bytes per particle update of the roofline: the particle's state (x, v, u_f, id and the two kernel
#: coefficients, 12 words) moved once; the grid velocity it gathers stays in cache for sorted particles.
#: The fused kernels keep a chunk in cache through all sub-steps of a fluid step, so they can beat it.
UPDATE_BYTES = 96


@njit(parallel=True, cache=True)
def _triad(a, b, c, s):
    for i in prange(a.size):
        a[i] = b[i] + s * c[i]


def best_time(fn, repeats: int = 5, warmup: bool = True) -> float:
    """The best of ``repeats`` timed calls of ``fn`` [s], after one untimed call if ``warmup``."""
    if warmup:
        fn()
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def triad_bandwidth(mbytes: int = 256, repeats: int = 10) -> float:
    """Best sustained triad bandwidth [bytes/s] over arrays of ``mbytes`` MB each."""
    n = mbytes * 2**20 // 8
    a, b, c = np.zeros(n), np.ones(n), np.full(n, 2.0)
    _triad(a, b, c, 3.0)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        _triad(a, b, c, 3.0)
        best = min(best, time.perf_counter() - t0)
    return 3 * 8 * n / best


class FFTProbe:
    """One forward and one inverse 3-D real FFT of ``N^3`` (FFTW_MEASURE plans, ``threads`` threads), ready to
    be timed again and again: a benchmark interleaves :meth:`time` with what it measures, so a drift of the
    machine changes both alike."""

    def __init__(self, n: int, threads: int):
        import pyfftw

        r = pyfftw.empty_aligned((n, n, n), dtype=np.float64)
        c = pyfftw.empty_aligned((n, n, n // 2 + 1), dtype=np.complex128)
        r[...] = np.random.default_rng(0).standard_normal(r.shape)
        self._fwd = pyfftw.FFTW(r, c, axes=(0, 1, 2), flags=("FFTW_MEASURE",), threads=threads)
        self._inv = pyfftw.FFTW(c, r, axes=(0, 1, 2), direction="FFTW_BACKWARD",
                                flags=("FFTW_MEASURE", "FFTW_DESTROY_INPUT"), threads=threads)
        self._fwd.execute()
        self._inv.execute()

    def time(self, repeats: int = 3) -> float:
        """Best time of ``repeats`` forward and of ``repeats`` inverse transforms, averaged [s] (the plans ran
        once when made: no warm-up here)."""
        return 0.5 * (best_time(self._fwd.execute, repeats, warmup=False)
                      + best_time(self._inv.execute, repeats, warmup=False))


def fft_time(n: int, threads: int, repeats: int = 3) -> float:
    """Best time of one forward and one inverse 3-D real FFT (FFTW_MEASURE, ``threads`` threads), averaged."""
    return FFTProbe(n, threads).time(5 * repeats)


def particle_roofline(bandwidth: float) -> float:
    """Particle sub-steps per second at the memory roofline (:data:`UPDATE_BYTES` per update)."""
    return bandwidth / UPDATE_BYTES


def report(bandwidth: float) -> str:
    return (f"limits measured in this run: triad bandwidth {bandwidth / 1e9:.1f} GB/s ({numba.get_num_threads()} "
            f"threads); particle roofline {particle_roofline(bandwidth) / 1e6:.0f} M sub-steps/s "
            f"({UPDATE_BYTES} B per sub-step)")
