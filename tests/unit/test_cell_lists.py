"""The cell lists of the real-partner models: made afresh (``cell_lists``, in parallel) and made again after a
push from those of before (``resort_by_cell``), the one order by (cell, id) whatever the thread count or the
particles' order in memory."""

import numpy as np
import pytest

from stocoll.collisions.cells import cell_keys, cell_lists, crowded_runs, places_of, resort_by_cell
from stocoll.collisions.pairs import crowded_cells

L, N_CELLS, M = 1.0, 12, 5000
FRAME = np.array([N_CELLS, 0, 0, 0], dtype=np.int64)
SHAPE = np.array([N_CELLS] * 3, dtype=np.int64)


def lists(x, ids, chunks):
    starts = np.zeros(N_CELLS**3 + 1, dtype=np.int64)
    order = np.empty(ids.size, dtype=np.int64)
    assert cell_lists(x, ids, N_CELLS / L, FRAME, SHAPE, starts, order, chunks) == ids.size
    return starts, order


def fresh(x, ids):
    """Order, crowded runs and cells of the lists made from scratch over the whole grid."""
    starts, order = lists(x, ids, 2)
    runs = np.zeros((3, ids.size), dtype=np.int64)
    n = crowded_cells(starts, FRAME, SHAPE, *runs)
    return order, runs[:, :n]


def test_the_lists_made_again_after_moves_are_the_fresh_lists():
    """Particles in a shuffled memory order move a little (a few percent change cell), and every other round
    are shuffled in memory too (as the cloud's sort by cell does): the lists made from the last ones are the
    fresh lists, entry for entry, in every one of ten rounds."""
    rng = np.random.default_rng(4)
    x = rng.random((3, M)) * L
    ids = rng.permutation(M).astype(np.int64)
    keys = np.empty(M, dtype=np.int64)
    order, _ = fresh(x, ids)
    cell_keys(x, N_CELLS / L, N_CELLS, keys)
    sorted_cells = keys[order].copy()
    index_of, before, work, moved, moved_at = (np.empty(M, dtype=np.int64) for _ in range(5))
    total_moved = 0
    for round_ in range(10):
        x = np.mod(x + 0.02 / N_CELLS * rng.standard_normal((3, M)), L)
        sorted_ids = ids[order]
        if round_ % 2:  # reordered in memory: where the sorted particles are now, from their ids
            perm = rng.permutation(M)
            x, ids = np.ascontiguousarray(x[:, perm]), ids[perm]
            places_of(ids, sorted_ids, index_of, before)
        else:
            before[:] = order
        cell_keys(x, N_CELLS / L, N_CELLS, keys)
        order = np.empty(M, dtype=np.int64)
        total_moved += resort_by_cell(keys, ids, M, before, sorted_cells, order, work, moved, moved_at)
        want, runs = fresh(x, ids)
        assert np.array_equal(order, want)
        assert np.array_equal(sorted_cells, keys[want])
        mine = np.zeros((3, M), dtype=np.int64)
        n = crowded_runs(sorted_cells, *mine)
        assert np.array_equal(mine[:, :n], runs)
    assert 0.01 * 10 * M < total_moved < 0.2 * 10 * M  # some moved, most did not


@pytest.mark.parametrize("n", [1, 2])
def test_crowded_runs_of_one_or_two_particles(n):
    """One particle is no run; two in one cell are one."""
    cells = np.zeros(n, dtype=np.int64)
    runs = np.zeros((3, 2), dtype=np.int64)
    got = crowded_runs(cells, *runs)
    assert got == n - 1
    if got:
        assert tuple(runs[:, 0]) == (0, 2, 0)


def by_cell_and_id(x, ids):
    """The same lists by NumPy: a lexicographic sort on (cell, id), and each cell's first entry."""
    ijk = np.minimum((x * N_CELLS / L).astype(np.int64), N_CELLS - 1)
    cell = np.ravel_multi_index(tuple(ijk), (N_CELLS,) * 3)
    order = np.lexsort((ids, cell))
    starts = np.concatenate([[0], np.cumsum(np.bincount(cell, minlength=N_CELLS**3))])
    return starts, order


@pytest.mark.parametrize("chunks", [1, 2, 7, N_CELLS**3 + 5])
def test_the_lists_are_the_sort_by_cell_and_id_on_any_chunk_count_and_memory_order(chunks):
    rng = np.random.default_rng(4)
    x = rng.random((3, M)) * L
    x[:, :40] = x[:, 40:80]  # some particles at the same place: ties in the cell, told apart by id
    ids = rng.permutation(M).astype(np.int64)
    starts, order = lists(x, ids, chunks)
    want_starts, want = by_cell_and_id(x, ids)
    assert np.array_equal(starts, want_starts)
    assert np.array_equal(order, want)
    perm = rng.permutation(M)  # reordered in memory: the same particles listed in the same places
    _, again = lists(np.ascontiguousarray(x[:, perm]), ids[perm], chunks)
    assert np.array_equal(ids[perm][again], ids[order])


def test_particles_outside_the_frame_are_not_listed():
    rng = np.random.default_rng(5)
    x = rng.random((3, M)) * L
    starts = np.zeros(2 * N_CELLS**2 + 1, dtype=np.int64)  # the first two planes of cells alone
    order = np.empty(M, dtype=np.int64)
    shape = np.array([2, N_CELLS, N_CELLS], dtype=np.int64)
    listed = cell_lists(x, np.arange(M, dtype=np.int64), N_CELLS / L, FRAME, shape, starts, order, 2)
    inside = np.flatnonzero(x[0] < 2 * L / N_CELLS)
    assert listed == inside.size == starts[-1]
    assert np.array_equal(np.sort(order[:listed]), inside)
