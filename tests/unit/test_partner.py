"""The fictitious partner of the stochastic models: velocity covariance (Eq. 18), reductions, position."""

import math

import numpy as np
import pytest

from stocoll.collisions.partner import (CovarianceError, elastic_changes, impact_normal, partner_coefficients,
                                       tangent_frame)
from stocoll.collisions.stochastic import partner_velocities
from stocoll.philox import ZIG_F, ZIG_K, ZIG_W

SP2, SF2 = 0.06, 0.09  # per-component variances [m^2/s^2]


def joint_real_and_fluid(r_fp, n, seed):
    """Real-particle and fluid velocities per component with variances SP2, SF2 and correlation r_fp."""
    rng = np.random.default_rng(seed)
    z1, z2 = rng.standard_normal((2, 3, n))
    v = math.sqrt(SP2) * z1
    f = math.sqrt(SF2) * (r_fp * z1 + math.sqrt(1 - r_fp**2) * z2)
    return v, f


def draw(model, r_fp, r_pp, n=200_000, seed=1):
    v, f = joint_real_and_fluid(r_fp, n, seed)
    a, b, c, _ = partner_coefficients(model, r_fp, r_pp, SP2, SF2)
    w = partner_velocities(v, f, np.arange(n, dtype=np.int64), a, b, c, np.uint64(seed), np.uint64(99), 5,
                           ZIG_K, ZIG_W, ZIG_F)
    return v, f, w


GRID = [(r_fp, r_pp) for r_fp in (0.0, 0.3, 0.6, 0.82) for r_pp in (0.1, 0.4, 0.7, 0.95)
        if r_pp >= 2 * r_fp**2 - 1]


@pytest.mark.parametrize("r_fp,r_pp", GRID)
def test_csop_reproduces_the_covariance_of_eq18(r_fp, r_pp):
    n = 200_000
    v, f, w = draw("csop", r_fp, r_pp, n)
    s_fp = r_fp * math.sqrt(SP2 * SF2)
    target = np.array([[SP2, s_fp, r_pp * SP2], [s_fp, SF2, s_fp], [r_pp * SP2, s_fp, SP2]])
    for comp in range(3):
        cov = np.cov(np.vstack([v[comp], f[comp], w[comp]]))
        # standard error of a sample covariance of Gaussians: sqrt((S_ii S_jj + S_ij^2) / n); 4.5 sigma
        se = np.sqrt((np.outer(np.diag(target), np.diag(target)) + target**2) / n)
        assert np.all(np.abs(cov - target) < 4.5 * se), (comp, cov, target)
    # components independent of each other
    assert abs(np.corrcoef(w[0], w[1])[0, 1]) < 4.5 / math.sqrt(n)


def test_csop_with_zero_r_fp_is_sop():
    assert partner_coefficients("csop", 0.0, 0.4, SP2, SF2)[:3] == pytest.approx(
        partner_coefficients("sop", 0.0, 0.4, SP2, SF2)[:3], abs=1e-15)
    _, _, w1 = draw("csop", 0.0, 0.4)
    _, _, w2 = draw("sop", 0.0, 0.4)
    np.testing.assert_allclose(w1, w2, atol=1e-15)


def test_csop_with_rpp_equal_rfp_squared_is_eq54():
    r_fp = 0.7
    a, b, c, _ = partner_coefficients("csop", r_fp, r_fp**2, SP2, SF2)
    # Eq. 54: v2 = R_fp sqrt(sp2/sf2) u_f + sqrt(1 - R_fp^2) sqrt(sp2) xi, independent of v1
    assert a == pytest.approx(0.0, abs=1e-15)
    assert b == pytest.approx(r_fp * math.sqrt(SP2 / SF2), rel=1e-14)
    assert c == pytest.approx(math.sqrt(1 - r_fp**2) * math.sqrt(SP2), rel=1e-14)


def test_outside_eq26_is_a_clear_error_or_a_projection():
    r_fp, r_pp = 0.9, 0.5  # 2 R_fp^2 - 1 = 0.62
    with pytest.raises(CovarianceError, match=r"Eq\. 26.*0\.62"):
        partner_coefficients("csop", r_fp, r_pp, SP2, SF2)
    a, b, c, used = partner_coefficients("csop", r_fp, r_pp, SP2, SF2, covariance="project")
    assert used == pytest.approx(2 * r_fp**2 - 1)
    assert c == 0.0 and all(math.isfinite(t) for t in (a, b))
    for bad in (dict(r_fp=1.0, r_pp=0.5), dict(r_fp=0.5, r_pp=float("nan")), dict(r_fp=0.5, r_pp=1.2)):
        with pytest.raises(CovarianceError):
            partner_coefficients("csop", bad["r_fp"], bad["r_pp"], SP2, SF2)


def test_tangent_frame_is_orthonormal_for_every_direction():
    rng = np.random.default_rng(3)
    dirs = list(rng.standard_normal((2000, 3))) + [np.array(d, float) for d in
                                                    ([0, 0, 1], [0, 0, -1], [1, 0, 0], [0, 1, 0], [1, 1, 0],
                                                     [1e-300, 0, -1], [0, 1e-17, 1])]
    for d in dirs:
        n = d / np.linalg.norm(d)
        f = tangent_frame(*n)
        t1, t2 = np.array(f[:3]), np.array(f[3:])
        m = np.vstack([n, t1, t2])
        np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-14)
        assert np.dot(np.cross(t1, t2), n) == pytest.approx(1.0)  # right-handed


def test_impact_points_uniform_on_the_cross_section_on_the_approaching_side():
    rng = np.random.default_rng(4)
    m = 100_000
    n = rng.standard_normal((m, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    beta, alpha = rng.random(m), 2 * np.pi * rng.random(m)
    k = np.array([impact_normal(*n[i], beta[i], alpha[i]) for i in range(m)])
    np.testing.assert_allclose(np.linalg.norm(k, axis=1), 1.0, atol=1e-14)  # partner at distance d_p
    kn = np.sum(k * n, axis=1)
    assert kn.min() >= 0  # approaching side: (x2 - x1).w > 0
    b = np.sqrt(1 - kn**2)
    # uniform on the disk: P(b < r) = r^2 -> b^2 uniform; polar angle in the local frame uniform
    from scipy import stats

    assert stats.kstest(b**2, "uniform").pvalue > 1e-3
    t = np.array([tangent_frame(*n[i]) for i in range(m)])
    phi = np.arctan2(np.sum(k * t[:, 3:], axis=1), np.sum(k * t[:, :3], axis=1)) % (2 * np.pi)
    assert stats.kstest(phi / (2 * np.pi), "uniform").pvalue > 1e-3


def _weighted_mean_and_error(x, wt):
    m = np.sum(wt * x) / np.sum(wt)
    return m, np.std(x) * np.sqrt(np.sum(wt**2)) / np.sum(wt)


def test_csop_collisions_keep_energy_and_fluid_covariance_where_sop_loses_covariance():
    """With Gaussian real particles correlated with the fluid (R_fp = 0.8), an elastic collision with the CSOP
    partner changes neither |v|^2 nor v.u_f on average over the LFA's |w|-weighted collisions: (v, partner) is
    exchangeable given u_f (Eq. 18). SOP's partner ignores u_f, so each collision removes covariance (Eq. 47)."""
    n = 400_000
    rng = np.random.default_rng(11)
    for model, keeps_covariance in (("csop", True), ("sop", False)):
        v, f, w = draw(model, 0.8, 0.6, n=n, seed=4)
        de, dc, wa = elastic_changes(v, w, f, rng)
        m_e, s_e = _weighted_mean_and_error(de, wa)
        m_c, s_c = _weighted_mean_and_error(dc, wa)
        assert abs(m_e) < 4 * s_e, (model, m_e, s_e)
        if keeps_covariance:
            assert abs(m_c) < 4 * s_c, (model, m_c, s_c)
        else:
            assert m_c < -10 * s_c, (model, m_c, s_c)


@pytest.mark.parametrize("model", ["sop", "csop"])
def test_the_collision_budget_of_uniformly_chosen_partners(model):
    """Collisions chosen without regard to ``|w|`` (the GFA): ``E[dv | w] = -w/2`` for impact points uniform on
    the cross-section, so per collision ``<d(v.u_f)> = -<(v - v2).u_f>/2``: ``-3/2 s_fp (1 - R_pp)`` for SOP's
    partner (it ignores the fluid), 0 for CSOP's (``v2.u_f`` as ``v.u_f``); and ``E[d|v|^2 | v, v2] =
    (|v2|^2 - |v|^2)/2``, zero on average for both (the partner has the particle's variance). The statistics'
    budget (``CollisionStatistics``) of the same collisions gives the same means."""
    from stocoll.statistics.collisions import CollisionStatistics

    n, r_fp, r_pp = 400_000, 0.8, 0.6
    v, f, w2 = draw(model, r_fp, r_pp, n=n, seed=5)
    de, dc, _ = elastic_changes(v, w2, f, np.random.default_rng(12))
    s_fp = r_fp * math.sqrt(SP2 * SF2)
    expected = -1.5 * s_fp * (1 - r_pp) if model == "sop" else 0.0
    se_c, se_e = np.std(dc) / math.sqrt(n), np.std(de) / math.sqrt(n)
    assert abs(dc.mean() - expected) < 4 * se_c, (dc.mean(), expected, se_c)
    assert abs(de.mean()) < 4 * se_e
    if model == "sop":
        assert abs(expected) > 20 * se_c  # the test tells the two partners apart
    # the same collisions through the statistics: the partner from the records, the real particle updated
    rng = np.random.default_rng(12)
    ww = v - w2
    wh = ww / np.linalg.norm(ww, axis=0)
    beta = rng.random(n)
    t = rng.standard_normal(v.shape)
    t -= np.sum(t * wh, axis=0) * wh
    t /= np.linalg.norm(t, axis=0)
    k = np.sqrt(1.0 - beta) * wh + np.sqrt(beta) * t
    st = CollisionStatistics(participants=1)
    st.add_records(v, w2, k, f, f, n, factors=np.array([[1.0], [0.0]]))
    assert st.budget[0] / st.budget[2] == pytest.approx(dc.mean(), rel=1e-12)
    assert st.budget[1] / st.budget[2] == pytest.approx(de.mean(), rel=1e-9, abs=1e-15)
    out = st.compute(count=n, interval_time=1.0, volume=1.0, diameter=1e-3, q_p2=1.5 * SP2, r_fp=r_fp)
    assert out["collision_source_qfp"] == pytest.approx(dc.mean() * out["collision_frequency"], rel=1e-12)


def lfa_collisions_against_own_bound(r_fp, r_pp, rate, counts=None, largest=None, n=100_000):
    """The particles the LFA's collision-only kernel changes, and those whose acceptance draw is below
    ``1 - exp(-rate n_p |w|)`` of the partner every particle would draw (Eq. 36): ``n_p`` = 1 (global) or,
    with block ``counts`` (64^3, int32) on a box of side 0.1, ``max(count - 1, 0)`` of the particle's cell
    (weight 1, block volume 1). ``largest`` is the kernel's screen, ``density[4]``."""
    from stocoll.collisions.stochastic import RECORD_FIELDS, collide_lfa
    from stocoll.particles.kernels import whole_frame
    from stocoll.philox import counter, philox_blocks

    step, key = 7, (np.uint64(11), np.uint64(23))
    v, f = joint_real_and_fluid(r_fp, n, seed=4)
    ids = np.arange(n, dtype=np.int64) * 3 + 5
    a, b, c, _ = partner_coefficients("csop", r_fp, r_pp, SP2, SF2)
    coefs = np.array([[a, b, c, 0.0]])
    # the partners and acceptance draws of every particle, as the kernel's counters give them (sub-step 0)
    partner = partner_velocities(v, f, ids, a, b, c, key[0], key[1], step, ZIG_K, ZIG_W, ZIG_F)
    words = philox_blocks(np.array([counter(i, step, 0, 0) for i in ids], dtype=np.uint64), np.array(key))
    draw = (words[:, 3].astype(float) + 0.5) * 2.3283064365386963e-10
    wabs = np.sqrt(np.sum((v - partner) ** 2, axis=0))
    x = np.random.default_rng(1).random((3, n)) * 0.1
    if counts is None:
        n_p, counts, largest = np.ones(n), np.zeros((1, 0, 0, 0), dtype=np.int32), 1.0
    else:
        cell = np.minimum((x * 640.0).astype(np.int64), 63)
        n_p = np.maximum(counts[0][cell[0], cell[1], cell[2]] - 1.0, 0.0)
    collides = (draw < -np.expm1(-(rate * n_p) * wabs)) & (wabs > 0)
    capacity = 256
    chunks = (n + 255) // 256
    records = np.empty((RECORD_FIELDS, chunks * capacity))
    count = np.zeros(chunks, dtype=np.int64)
    after = v.copy()
    collide_lfa(x, after, f, ids, 0.1, coefs, 1, np.zeros(n, dtype=np.int64), np.zeros((1, 1, 6)), np.zeros(1), 1.0,
                key, step, 0, (ZIG_K, ZIG_W, ZIG_F), records, count, capacity, np.empty((chunks, 2, 256)), 640.0, 64,
                (rate, 1.0, 1.0, 1.0, largest), counts, whole_frame(64))
    changed = np.any(after != v, axis=0)
    return changed, collides, int(count.sum())


@pytest.mark.parametrize("r_fp,r_pp,rate", [(0.82, 0.7, 0.6), (0.6, 2 * 0.6**2 - 1, 0.6), (0.3, 0.4, 4.0)])
def test_lfa_collides_exactly_the_particles_whose_draw_is_below_the_probability_of_their_partner(r_fp, r_pp, rate):
    """The LFA kernel draws the partner only where the acceptance draw is below the bound on its probability;
    the particles that collide are exactly those whose draw is below ``1 - exp(-g0 pi d^2 dt n_p |w|)`` of the
    partner every particle would draw (Eq. 36), also with ``c' = 0`` (R_pp on the bound of Eq. 26), where the
    bound is ``|w|`` itself up to round-off."""
    changed, collides, recorded = lfa_collisions_against_own_bound(r_fp, r_pp, rate)
    assert collides.sum() > 0.05 * len(collides)
    assert recorded == int(collides.sum())
    assert np.array_equal(changed, collides)


@pytest.mark.parametrize("spare", [1.0, 3.0])
def test_the_lfa_screen_with_the_fullest_block_keeps_each_particle_to_its_own_local_n_p(spare):
    """With local block counts the kernel screens every particle with the fullest block's ``n_p``
    (``density[4]``) and tries the survivors against their own: the particles that collide are exactly those
    whose draw is below the probability with their own cell's ``n_p``, with the screen at the largest ``n_p``
    or above it. A screen well below it loses collisions (the bound it multiplies is about ten times a
    typical ``|w|``, so only a screen far below the fullest block's ``n_p`` cuts)."""
    counts = np.random.default_rng(8).poisson(2.0, (1, 64, 64, 64)).astype(np.int32)
    counts[0, 10:20, :, :] *= 4  # a dense slab: its particles' n_p is several times the others'
    largest = max(float(counts[0].max()) - 1.0, 0.0)
    changed, collides, recorded = lfa_collisions_against_own_bound(0.6, 0.4, 0.15, counts, spare * largest)
    assert collides.sum() > 0.02 * len(collides)
    assert recorded == int(collides.sum())
    assert np.array_equal(changed, collides)
    low, _, _ = lfa_collisions_against_own_bound(0.6, 0.4, 0.15, counts, 0.02 * largest)
    assert low.sum() < collides.sum()  # the test sees a screen that cuts
