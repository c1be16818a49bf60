"""Particles listed per grid cell, by id within a cell: the lists the real-partner models draw from.

The order depends on the cells and the ids alone, not on the particles' order in memory, so a partner
picked by its place in a list is the same on any number of threads or MPI ranks.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..particles.kernels import _local

__all__ = ["cell_lists"]


@njit(cache=True, nogil=True)
def cell_lists(x, ids, inv_dx, frame, shape, starts, order):
    """The particles ``x, ids`` ((3, m), (m,)) listed per grid cell of the cells ``frame`` holds (``shape``
    (3,)), by id within a cell: ``starts`` (cells + 1,) the first entry of each cell (C order) and ``order``
    (m,) the particles' indices. Returns the number listed (particles outside the frame are not)."""
    n = frame[0]
    m0, m1, m2 = shape[0], shape[1], shape[2]
    cells = m0 * m1 * m2
    starts[:] = 0
    cell = np.empty(x.shape[1], dtype=np.int64)
    for p in range(x.shape[1]):
        i = _local(min(int(x[0, p] * inv_dx), n - 1), frame[1], m0, n)
        j = _local(min(int(x[1, p] * inv_dx), n - 1), frame[2], m1, n)
        k = _local(min(int(x[2, p] * inv_dx), n - 1), frame[3], m2, n)
        c = (i * m1 + j) * m2 + k if (0 <= i < m0 and 0 <= j < m1 and 0 <= k < m2) else -1
        cell[p] = c
        if c >= 0:
            starts[c + 1] += 1
    for c in range(cells):
        starts[c + 1] += starts[c]
    fill = starts[:cells].copy()
    for p in range(x.shape[1]):
        c = cell[p]
        if c >= 0:
            order[fill[c]] = p
            fill[c] += 1
    for c in range(cells):  # by id within the cell (a few entries: insertion sort)
        for a in range(starts[c] + 1, starts[c + 1]):
            q = order[a]
            b = a - 1
            while b >= starts[c] and ids[order[b]] > ids[q]:
                order[b + 1] = order[b]
                b -= 1
            order[b + 1] = q
    return starts[cells]
