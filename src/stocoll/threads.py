"""Thread settings shared by the Numba kernels and the FFT library.

Numba's OpenMP workers spin for a while after each parallel region; on a
machine with few cores they then steal the cores FFTW's own threads need
(measured here: a 64^3 LES right-hand side took 76 ms with spinning workers,
15 ms without). Unless the user has set it, ``GOMP_SPINCOUNT`` is therefore
set to 0 before Numba starts its thread pool. This must happen before the
first parallel kernel runs, so :mod:`stocoll` imports this module first.
"""

from __future__ import annotations

import os

os.environ.setdefault("GOMP_SPINCOUNT", "0")


def available_cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def set_threads(threads: int | None) -> int:
    """Set the Numba thread count (``None``: all available cores); returns the count used."""
    import numba

    n = available_cores() if threads is None else int(threads)
    n = max(1, min(n, numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(n)
    return n
