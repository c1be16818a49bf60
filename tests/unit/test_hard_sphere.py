"""The binary hard-sphere collision and the contact-time solver (paper Eqs. 11-12, with the sign trap fixed)."""

import numpy as np
import pytest
from numba import njit

from stocoll.collisions import collide_pair, contact_time
from stocoll.collisions.hard_sphere import may_touch


@njit
def _collide(v1, v2, k, m1, m2, e):
    a, b = collide_pair((v1[0], v1[1], v1[2]), (v2[0], v2[1], v2[2]), (k[0], k[1], k[2]), m1, m2, e)
    return np.array(a), np.array(b)


@njit
def _contact(r, w, d, h):
    return contact_time((r[0], r[1], r[2]), (w[0], w[1], w[2]), d, h)


def test_head_on_equal_masses_exchange_velocities():
    a, b = _collide(np.array([1.0, 0, 0]), np.array([-0.5, 0, 0]), np.array([1.0, 0, 0]), 1.0, 1.0, 1.0)
    np.testing.assert_allclose(a, [-0.5, 0, 0], atol=1e-15)
    np.testing.assert_allclose(b, [1.0, 0, 0], atol=1e-15)


def test_oblique_collision_against_analytic_result():
    """Normal components exchange (equal masses, elastic), tangential components are kept."""
    k = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    v1, v2 = np.array([1.0, 0.2, 0.3]), np.array([0.0, -0.4, 0.1])
    a, b = _collide(v1, v2, k, 1.0, 1.0, 1.0)
    n1, n2 = v1 @ k, v2 @ k
    np.testing.assert_allclose(a, v1 - n1 * k + n2 * k, atol=1e-15)
    np.testing.assert_allclose(b, v2 - n2 * k + n1 * k, atol=1e-15)


@pytest.mark.parametrize("m1,m2", [(1.0, 1.0), (1.0, 3.7), (8.0, 0.5)])
@pytest.mark.parametrize("e", [1.0, 0.8, 0.0])
def test_conservation_and_restitution(m1, m2, e):
    rng = np.random.default_rng(int(10 * m1 + m2 + 7 * e))
    for _ in range(200):
        v1, v2 = rng.standard_normal(3), rng.standard_normal(3)
        k = rng.standard_normal(3)
        k /= np.linalg.norm(k)
        if (v1 - v2) @ k <= 0:
            k = -k  # approaching
        a, b = _collide(v1, v2, k, m1, m2, e)
        np.testing.assert_allclose(m1 * a + m2 * b, m1 * v1 + m2 * v2, atol=1e-13)  # momentum
        wk, wk2 = (v1 - v2) @ k, (a - b) @ k
        assert wk2 == pytest.approx(-e * wk, abs=1e-13)  # normal relative velocity reversed, scaled
        assert wk2 <= 1e-15  # the pair separates
        ke0 = 0.5 * (m1 * v1 @ v1 + m2 * v2 @ v2)
        ke1 = 0.5 * (m1 * a @ a + m2 * b @ b)
        loss = 0.5 * (1 - e**2) * m1 * m2 / (m1 + m2) * wk**2
        assert ke0 - ke1 == pytest.approx(loss, abs=1e-12 * ke0)  # exact for e = 1: no change


def test_the_pair_resolves_alike_to_the_last_bit_in_either_order():
    """Swapping the pair's roles (``k`` reversed) swaps the outcome exactly, for any masses and restitution:
    ranks that number a pair across their boundary in opposite orders give its particles the same velocities."""
    rng = np.random.default_rng(5)
    for _ in range(2000):
        v1, v2 = rng.standard_normal(3), rng.standard_normal(3)
        k = rng.standard_normal(3)
        k /= np.linalg.norm(k)
        if (v1 - v2) @ k <= 0:
            k = -k
        m1, m2 = np.exp(rng.normal(0.0, 2.0, 2))  # the masses of log-normal diameters
        e = rng.uniform(0.1, 1.0)
        a, b = _collide(v1, v2, k, m1, m2, e)
        b2, a2 = _collide(v2, v1, -k, m2, m1, e)
        assert np.array_equal(a, a2) and np.array_equal(b, b2)


def test_receding_pair_is_left_alone():
    v1, v2 = np.array([-1.0, 0, 0]), np.array([1.0, 0, 0])
    a, b = _collide(v1, v2, np.array([1.0, 0, 0]), 1.0, 1.0, 1.0)
    np.testing.assert_array_equal(a, v1)
    np.testing.assert_array_equal(b, v2)


def test_contact_time_of_crossing_pair():
    """Two spheres that would pass through each other within the horizon touch at the first root."""
    d = 1e-3
    r = np.array([5e-3, 0.2e-3, 0.0])
    w = np.array([-10.0, 0.0, 0.0])  # closes 10 m/s: a sub-step of 1e-3 s would jump right through
    t = _contact(r, w, d, 1e-3)
    x = r + w * t
    assert 0 < t < 1e-3 and np.linalg.norm(x) == pytest.approx(d, rel=1e-12)
    expected = (5e-3 - np.sqrt(d**2 - 0.2e-3**2)) / 10.0
    assert t == pytest.approx(expected, rel=1e-12)


def test_contact_time_edge_cases():
    d = 1e-3
    assert _contact(np.array([2e-3, 0, 0]), np.array([1.0, 0, 0]), d, 1.0) == -1.0  # receding
    assert _contact(np.array([2e-3, 0, 0]), np.array([-1.0, 0, 0]), d, 1e-4) == -1.0  # beyond the horizon
    assert _contact(np.array([2e-3, 2e-3, 0]), np.array([-1.0, 0, 0]), d, 1.0) == -1.0  # misses
    assert _contact(np.array([0.9e-3, 0, 0]), np.array([-1.0, 0, 0]), d, 1.0) == 0.0  # overlapping, approaching
    # grazing at a large distance: the stable formula keeps full precision
    t = _contact(np.array([1.0, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0]), d, 2.0)
    assert t == pytest.approx(1.0 - d, rel=1e-14)


@njit
def _screened(r, w, d, h):
    """may_touch and contact_time of every pair (rows of r, w)."""
    n = r.shape[0]
    may = np.empty(n, dtype=np.bool_)
    t = np.empty(n)
    for p in range(n):
        a = (r[p, 0], r[p, 1], r[p, 2])
        b = (w[p, 0], w[p, 1], w[p, 2])
        may[p] = may_touch(a, b, d, h)
        t[p] = contact_time(a, b, d, h)
    return may, t


def test_the_cheap_screen_rules_out_only_pairs_that_do_not_touch():
    """``may_touch`` is a necessary condition of a contact: over a million random pairs around the contact
    distance (the DPS scan's neighbours: gaps up to a diameter, relative velocities of a fifth of a diameter
    per horizon per component), none it rules out has a contact time, every contact passes it, and it rules
    out every pair beyond reach in the horizon, most of them, which is what it is for."""
    rng = np.random.default_rng(7)
    d, h, n = 1e-3, 1.0, 1_000_000
    direction = rng.standard_normal((n, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    r = direction * rng.uniform(0.5 * d, 2.0 * d, n)[:, None]
    w = rng.standard_normal((n, 3)) * 0.2 * d / h
    # and pairs that graze the contact distance at the horizon, where round-off could matter
    graze = rng.random(n) < 0.1
    t_end = r + w * h
    r[graze] -= t_end[graze] - direction[graze] * d * (1.0 + rng.uniform(-1e-9, 1e-9, graze.sum()))[:, None]
    may, t = _screened(r, w, d, h)
    touches = t >= 0.0
    assert touches.sum() > 10_000 and not np.any(touches & ~may)
    # beyond reach: |r|^2 - 2 |r| |w| h above d^2 bounds the screen's test from below (r.w >= -|r||w|)
    rn, wn = np.linalg.norm(r, axis=1), np.linalg.norm(w, axis=1)
    beyond = rn**2 - 2.0 * rn * wn * h > 1.01 * d**2
    assert beyond.mean() > 0.3 and not may[beyond].any()
    assert (~may).mean() > 0.5


def test_dps_substep_with_unequal_spheres_gives_the_head_on_solution():
    """Spheres of 0.02 and 0.04 m (masses 1 and 8) head on: contact at 0.03 m apart, after it
    v1 = (m1 - m2)/(m1 + m2) u and v2 = 2 m1/(m1 + m2) u, each moving on from the contact point."""
    from stocoll.collide import dps_substep

    x0 = np.array([[0.3, 0.4], [0.5, 0.5], [0.5, 0.5]])
    v = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    dt = 0.1
    x1 = x0 + v * dt
    x1, v1, rec = dps_substep(x0, x1, v, diameter=np.array([0.02, 0.04]), masses=np.array([1.0, 8.0]),
                              box_length=1.0, dt=dt)
    assert rec["collisions"] == 1 and rec["t"][0] == pytest.approx(0.07, rel=1e-12)
    np.testing.assert_allclose(v1[0], [-7 / 9, 2 / 9], rtol=1e-12)
    np.testing.assert_allclose(x1[0], [0.37 - 7 / 9 * 0.03, 0.4 + 2 / 9 * 0.03], rtol=1e-12)
    with pytest.raises(ValueError, match=r"diameter has shape \(3,\), expected one value or \(2,\)"):
        dps_substep(x0, x0, v, diameter=np.ones(3) * 0.01, box_length=1.0, dt=dt)


def test_the_cell_sort_is_the_stable_sort_by_cell_on_any_thread_or_chunk_count():
    """``sort_cells`` gives what a stable sort by cell gives: particles by cell, by index within a cell, the
    cells' first slots, and the copies in that order; on 1 and 2 threads, its cells in 1, 2, 7 and more chunks
    than there are cells."""
    import numba

    from stocoll.collisions import dps

    rng = np.random.default_rng(3)
    n, length = 20_000, 1.0
    x0 = rng.random((3, n)) * length
    x0[:, :50] = x0[:, 50:100]  # some particles sharing a cell
    u = rng.standard_normal((3, n))
    ws = dps.Workspace().ensure(n)
    ws.radius[:] = rng.random(n)
    nc = 23  # slabs of unequal sizes, not a power of two
    ws.cells(nc)
    side = length / nc
    idx = np.minimum((x0 / side).astype(np.int64), nc - 1)
    cell = (idx[0] * nc + idx[1]) * nc + idx[2]
    expected = np.argsort(cell, kind="stable")
    starts = np.searchsorted(cell[expected], np.arange(nc**3 + 1))
    threads = numba.get_num_threads()
    try:
        for t, chunks in [(1, 1), (threads, 1), (threads, 2), (threads, 7), (threads, nc**3 + 5)]:
            numba.set_num_threads(t)
            ws.start[:] = -1
            ws.order[:] = -1
            dps.sort_cells(x0, u, ws.radius, length, nc, ws.cell, ws.start, ws.order, ws.sp, chunks)
            assert np.array_equal(ws.order, expected) and np.array_equal(ws.start, starts)
            assert np.array_equal(ws.sp[:, :3].T, x0[:, expected]) and np.array_equal(ws.sp[:, 3:6].T, u[:, expected])
            assert np.array_equal(ws.sp[:, 6], ws.radius[expected])
            assert ws.sp.ctypes.data % 64 == 0 and ws.sp.strides == (64, 8)  # one particle a cache line
    finally:
        numba.set_num_threads(threads)


def test_the_contact_search_refuses_non_finite_positions_and_accepts_no_particles():
    """A NaN position stops the sub-step with a message (the largest displacement cannot size the cells); a
    rank's empty block, with one diameter or one per particle, collides nothing."""
    from stocoll.collisions.dps import collide_substep

    rng = np.random.default_rng(8)
    x0 = rng.random((3, 100))
    x1 = x0.copy()
    x1[1, 17] = np.nan
    with pytest.raises(FloatingPointError, match="displacement in a sub-step is not finite"):
        collide_substep(x0, x1, np.zeros((3, 100)), 0.01, 1.0, 0.1)
    empty = np.empty((3, 0))
    for diameter in (0.01, np.empty(0)):
        rec = collide_substep(empty, empty.copy(), empty.copy(), diameter, 1.0, 0.1,
                              mass=None if np.ndim(diameter) == 0 else np.empty(0))
        assert rec["collisions"] == 0
