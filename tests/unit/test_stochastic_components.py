"""Components of the stochastic models: R_pp models, g0, Eq. 45/46, local number density, on-line estimates."""

import math

import numpy as np
import pytest

from stocoll.collisions import correlation
from stocoll.collisions.estimates import ModelStatistics
from stocoll.collisions.frequency import block_counts, collision_probability, gfa_frequency, radial_distribution


def test_rpp_models_at_the_papers_stokes_numbers():
    st = (0.79, 1.5, 2.9, 5.8)
    # shared/paper/cases.md: Sommerfeld 0.61/0.52/0.43/0.33, Zaichik (z = 0.4) 0.58/0.41/0.26/0.15
    assert [round(correlation.r_pp("sommerfeld", st_t=s), 2) for s in st] == [0.61, 0.52, 0.43, 0.33]
    assert [round(correlation.r_pp("zaichik", st_t=s, z=0.4), 2) for s in st] == [0.58, 0.41, 0.26, 0.15]
    assert correlation.r_pp("rfp2", r_fp=0.82) == pytest.approx(0.6724)
    assert correlation.r_pp("constant", constant=0.3) == 0.3
    assert correlation.zaichik(0.0, 0.4) == 1.0 and correlation.sommerfeld(0.0) == 1.0  # tracers: R_pp -> 1
    assert math.isnan(correlation.r_pp("sommerfeld", st_t=math.nan))
    with pytest.raises(ValueError, match="sommerfeld"):
        correlation.r_pp("somerfeld", st_t=1.0)


def test_g0_and_frequencies():
    assert radial_distribution("one", 0.044) == 1.0
    assert radial_distribution("carnahan_starling", 0.044) == pytest.approx((1 - 0.022) / 0.956**3)
    f = gfa_frequency(1.0, 6.56e-4, 2.98e8, 2 * 0.09 / 3, 0.82)
    # cases.md: GFA f_c of case I "about 130 1/s" for q_p^2 ~ 0.09
    assert 100 < f < 160
    assert gfa_frequency(1.0, 1e-3, 1e8, 0.04, 0.0) == pytest.approx(4 * math.sqrt(math.pi) * 1e-6 * 1e8 * 0.2)
    assert collision_probability(100.0, 1e-4) == pytest.approx(1 - math.exp(-1e-2), rel=1e-15)


def test_block_counts_are_the_3x3x3_sums():
    rng = np.random.default_rng(2)
    n, length = 8, 2.0
    x = rng.random((3, 5000)) * length
    got, frame = block_counts(x, length, n)
    assert list(frame) == [n, 0, 0, 0]
    h = np.zeros((n, n, n), dtype=int)
    idx = np.minimum((x * n / length).astype(int), n - 1)
    np.add.at(h, tuple(idx), 1)
    want = sum(np.roll(h, (a, b, c), axis=(0, 1, 2)) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1))
    np.testing.assert_array_equal(got, want)
    assert got.sum() == 27 * 5000


def test_online_estimates_running_average_and_given_values():
    est = ModelStatistics(window=0.01)
    est.update((0.3, 0.4, 0.2, 50.0), 0.001)  # the first sample starts the average
    assert est.sigma_p2 == pytest.approx(0.1) and est.r_fp == pytest.approx(0.2 / math.sqrt(0.12))
    est.update((0.6, 0.4, 0.2, 50.0), 0.001)
    assert est.moments[0] == pytest.approx(0.3 + (1 - math.exp(-0.1)) * 0.3)
    assert est.tau_fp == pytest.approx(0.02) and est.st_t(0.026) == pytest.approx(0.02 / 0.026)
    given = ModelStatistics(0.01, {"r_fp": 0.82, "q_p2": 0.09, "st_t": None})
    given.update((0.3, 0.4, 0.2, 50.0), 0.001)
    assert given.r_fp == 0.82 and given.sigma_p2 == pytest.approx(0.06) and given.st_t(0.026) == pytest.approx(
        0.02 / 0.026)
    with pytest.raises(ValueError, match="window"):
        ModelStatistics(0.0)


def test_cell_estimates_are_the_moments_of_each_cell():
    from stocoll.collisions.estimates import CellStatistics

    rng = np.random.default_rng(4)
    n, length = 20000, 2.0
    x = rng.random((3, n)) * length
    v, uf = rng.standard_normal((2, 3, n))
    v *= 1 + (x[0] > 1.0)  # hotter in the upper half along x
    cs = CellStatistics(2, length, window=0.01)
    cs.update(x, v, uf, 0.001)
    cell = cs.cell_of(x)
    for e in range(8):
        m = cell == e
        np.testing.assert_allclose(cs.moments[e], [np.mean(np.sum(v[:, m] ** 2, 0)), np.mean(np.sum(uf[:, m] ** 2, 0)),
                                                   np.mean(np.sum(v[:, m] * uf[:, m], 0))], rtol=1e-12)
    fallback = ModelStatistics(0.01)
    fallback.update((3.0, 3.0, 0.0, 1.0), 0.001)
    sp2, sf2, r = cs.inputs(fallback)
    assert sp2[7] / sp2[0] == pytest.approx(4.0, rel=0.05)  # cell 7: x > 1; cell 0: x < 1
    cs2 = CellStatistics(4, length, window=0.01, min_particles=10**6)  # every cell too thin: the cloud's values
    cs2.update(x, v, uf, 0.001)
    assert np.allclose(cs2.inputs(fallback)[0], 1.0)
