"""The cell lists of the real-partner models: made afresh (``cell_lists``) and made again after a push from
those of before (``resort_by_cell``), the same lists whatever the particles' order in memory."""

import numpy as np
import pytest

from stocoll.collisions.cells import cell_keys, cell_lists, crowded_runs, places_of, resort_by_cell
from stocoll.collisions.pairs import crowded_cells

L, N_CELLS, M = 1.0, 12, 5000


def fresh(x, ids):
    """Order, crowded runs and cells of the lists made from scratch over the whole grid."""
    starts = np.zeros(N_CELLS**3 + 1, dtype=np.int64)
    order = np.empty(ids.size, dtype=np.int64)
    frame = np.array([N_CELLS, 0, 0, 0], dtype=np.int64)
    shape = np.array([N_CELLS] * 3, dtype=np.int64)
    assert cell_lists(x, ids, N_CELLS / L, frame, shape, starts, order) == ids.size
    runs = np.zeros((3, ids.size), dtype=np.int64)
    n = crowded_cells(starts, frame, shape, *runs)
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
