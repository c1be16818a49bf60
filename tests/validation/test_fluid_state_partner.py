"""CSOP conditioned on the fluid's state (``collisions = 'csop-acceleration'``) on a Gaussian gas.

Real particles whose velocity ``v`` is jointly Gaussian with the fluid velocity seen ``u_f`` and its rate of
change ``a_f`` (prescribed covariances, per component). The partner ``B_u u_f + B_a a_f + sigma_r xi``
(:func:`~stocoll.collisions.fluid_state.state_coefficients`, drawn by the LFA kernel's counters) has the
particle's variance and covariances with ``u_f`` and ``a_f``; so an elastic collision with it keeps, averaged
over the LFA's ``|w|``-weighted selection, the energy and both covariances. CSOP's partner (Eq. 30, ``u_f``
alone) keeps the covariance with ``u_f`` but changes the one with ``a_f``. A partner whose residual ``v - B s``
is correlated with the particle's (``stochastic.residual_correlation``) is exchangeable with it too, and the
pairs the ``|w|``-weighted selection picks have the residual correlation and mean ``|w|`` of the Gaussian
theory; the cloud's own neighbours in a grid cell measure a within-cell correlation.
"""

import math

import numpy as np
import pytest

from stocoll.collisions import COLLISION_MODELS
from stocoll.collisions.cells import cell_lists
from stocoll.collisions.fluid_state import (
    RHO_LIMIT,
    cell_pair_sums,
    colliding_correlation,
    colliding_mean_speed,
    correlated_partner,
    prior_correlation,
    residual_correlation,
    state_coefficients,
    state_moments,
)
from stocoll.collisions.partner import elastic_changes, partner_coefficients
from stocoll.collisions.stochastic import partner_velocities
from stocoll.config.schema import ParticleCloudConfig
from stocoll.philox import ZIG_F, ZIG_K, ZIG_W

#: per-component covariance of (v, u_f, a_f) [m^2/s^2, m^2/s^3, m^2/s^4]: v correlated 0.8 with u_f and
#: -0.4 with a_f, the fluid's velocity and acceleration 0.1 with each other
SIGMA = np.array([0.06, 0.09, 4.0])
CORR = np.array([[1.0, 0.8, -0.4], [0.8, 1.0, 0.1], [-0.4, 0.1, 1.0]])


def gas(n, seed):
    cov = CORR * np.sqrt(np.outer(SIGMA, SIGMA))
    z = np.random.default_rng(seed).standard_normal((3, 3, n))  # (variable, component, particle)
    x = np.einsum("ij,jkn->ikn", np.linalg.cholesky(cov), z)
    return x[0], x[1], x[2]


def weighted(x, w):
    """Mean of ``x`` weighted by ``w``, and its standard error."""
    m = np.sum(w * x) / np.sum(w)
    return m, math.sqrt(np.sum((w * (x - m)) ** 2)) / np.sum(w)


def test_the_partner_has_the_particles_variance_and_covariances_with_the_fluids_state():
    n = 400_000
    v, f, a = gas(n, 1)
    bu, ba, sr = state_coefficients(state_moments(v, f, a) / n)
    v2 = partner_velocities(v, bu * f + ba * a, np.arange(n, dtype=np.int64), 0.0, 1.0, sr, np.uint64(3),
                            np.uint64(4), 2, ZIG_K, ZIG_W, ZIG_F)
    cov = CORR * np.sqrt(np.outer(SIGMA, SIGMA))
    for got, want, name in ((np.mean(v2 * v2), cov[0, 0], "var v2"), (np.mean(v2 * f), cov[0, 1], "cov(v2, u_f)"),
                            (np.mean(v2 * a), cov[0, 2], "cov(v2, a_f)")):
        # the sampling error of a product moment of Gaussians is below sqrt(2) of the product of the sigmas
        error = math.sqrt(2.0 * cov[0, 0] * max(cov[0, 0], cov[1, 1], cov[2, 2]) / (3 * n))
        assert abs(got - want) < 5 * error + 5e-3 * abs(want), (name, got, want)
    # the implied R_pp: the share of v's variance the fluid's state explains
    r_pp = 1.0 - sr * sr / cov[0, 0]
    explained = cov[0, 1:] @ np.linalg.solve(cov[1:, 1:], cov[0, 1:]) / cov[0, 0]
    assert abs(r_pp - explained) < 0.01


def test_collisions_keep_energy_and_both_covariances_where_csop_changes_the_one_with_the_rate():
    n = 400_000
    v, f, a = gas(n, 2)
    ids = np.arange(n, dtype=np.int64)
    bu, ba, sr = state_coefficients(state_moments(v, f, a) / n)
    state = partner_velocities(v, bu * f + ba * a, ids, 0.0, 1.0, sr, np.uint64(5), np.uint64(6), 3, ZIG_K,
                               ZIG_W, ZIG_F)
    r_fp = float(np.mean(v * f) / math.sqrt(np.mean(v * v) * np.mean(f * f)))
    ca, cb, cc, _ = partner_coefficients("csop", r_fp, 0.7, float(np.mean(v * v)), float(np.mean(f * f)))
    csop = partner_velocities(v, f, ids, ca, cb, cc, np.uint64(5), np.uint64(6), 3, ZIG_K, ZIG_W, ZIG_F)
    for partner, keeps_rate in ((state, True), (csop, False)):
        de, dc, wa = elastic_changes(v, partner, f, np.random.default_rng(7))
        _, da, _ = elastic_changes(v, partner, a, np.random.default_rng(7))  # the same impact points
        for change in (de, dc):
            m, s = weighted(change, wa)
            assert abs(m) < 4 * s, (m, s)
        m, s = weighted(da, wa)
        if keeps_rate:
            assert abs(m) < 4 * s, (m, s)
        else:
            assert abs(m) > 10 * s, (m, s)


def test_without_information_in_the_rate_the_partner_is_eq54s():
    n = 100_000
    v, f, _ = gas(n, 3)
    bu, ba, sr = state_coefficients(state_moments(v, f, np.zeros_like(f)) / n)
    vv, vu, uu = np.mean(np.sum(v * v, 0)), np.mean(np.sum(v * f, 0)), np.mean(np.sum(f * f, 0))
    assert ba == 0.0
    assert math.isclose(bu, vu / uu, rel_tol=1e-12)
    assert math.isclose(sr, math.sqrt((vv - vu * vu / uu) / 3), rel_tol=1e-12)


# --------------------------------------------------------------------------- residuals correlated beyond the state
@pytest.mark.parametrize("rho", [0.0, 0.25, 0.6])
def test_a_correlated_partner_is_exchangeable_with_the_particle_given_the_fluids_state(rho):
    """``v2 = B s + rho (v1 - B s) + sqrt(1 - rho^2) sigma_r xi`` (``correlated_partner``, drawn by the LFA
    kernel's counters) has the particle's variance and covariances with ``u_f`` and ``a_f`` and residual
    correlation ``rho``; elastic collisions weighted by ``|w|`` keep the energy and both covariances within 4
    standard errors; the colliding pairs' residual correlation is ``colliding_correlation``'s ``(7 rho - 1) /
    (7 - rho)`` and their mean ``|w|`` ``colliding_mean_speed``'s ``1.5 sqrt(pi) sqrt(1 - rho) sigma_r`` (the
    chi distribution of ``r1 - r2``), within 4 standard errors, and ``prior_correlation`` gives ``rho`` back."""
    n = 400_000
    v, f, a = gas(n, 4)
    ids = np.arange(n, dtype=np.int64)
    bu, ba, sr = state_coefficients(state_moments(v, f, a) / n)
    ca, cb, cc = correlated_partner(sr, rho)
    given = bu * f + ba * a
    v2 = partner_velocities(v, given, ids, ca, cb, cc, np.uint64(8), np.uint64(9), 5, ZIG_K, ZIG_W, ZIG_F)
    cov = CORR * np.sqrt(np.outer(SIGMA, SIGMA))
    for got, want, name in ((np.mean(v2 * v2), cov[0, 0], "var v2"), (np.mean(v2 * f), cov[0, 1], "cov(v2, u_f)"),
                            (np.mean(v2 * a), cov[0, 2], "cov(v2, a_f)")):
        error = math.sqrt(2.0 * cov[0, 0] * max(cov[0, 0], cov[1, 1], cov[2, 2]) / (3 * n))
        assert abs(got - want) < 5 * error + 5e-3 * abs(want), (name, got, want)
    r1, r2 = v - given, v2 - given
    got = np.mean(r1 * r2) / (sr * sr)
    assert abs(got - rho) < 5 / math.sqrt(3 * n), (got, rho)
    de, dc, wa = elastic_changes(v, v2, f, np.random.default_rng(10))
    _, da, _ = elastic_changes(v, v2, a, np.random.default_rng(10))  # the same impact points
    for change in (de, dc, da):
        m, e = weighted(change, wa)
        assert abs(m) < 4 * e, (m, e)
    m, e = weighted(wa, wa)
    assert abs(m - colliding_mean_speed(sr, rho)) < 4 * e, (m, e)
    c = np.sum(wa * np.sum(r1 * r2, 0)) / np.sum(wa * 0.5 * np.sum(r1 * r1 + r2 * r2, 0))
    assert abs(c - colliding_correlation(rho)) < 5 / math.sqrt(n), (c, colliding_correlation(rho))
    assert math.isclose(prior_correlation(colliding_correlation(rho)), rho, abs_tol=1e-14)


def test_rho_zero_is_the_partner_of_the_fluids_state_alone():
    """``correlated_partner(sigma_r, 0)`` is ``(0, 1, sigma_r)`` exactly (the model without the setting, to the
    last bit); values outside (-1, 1) are refused with the range."""
    assert correlated_partner(0.123, 0.0) == (0.0, 1.0, 0.123)
    for bad in (1.0, -1.0, math.nan):
        with pytest.raises(ValueError, match=r"must be a number in \(-1, 1\)"):
            correlated_partner(0.1, bad)


def cell_gas(rho, n_cells, per_cell, seed):
    """Particles at uniform places in the unit box, ``n_cells`` per side, their residuals ``sqrt(rho) C + sqrt(1 -
    rho) e``: ``C`` one normal vector per grid cell, ``e`` one per particle, so two of one cell are correlated
    ``rho``, of two cells 0."""
    rng = np.random.default_rng(seed)
    m = n_cells**3 * per_cell
    x = rng.random((3, m))
    cell = np.ravel_multi_index(tuple(np.minimum((x * n_cells).astype(np.int64), n_cells - 1)), (n_cells,) * 3)
    common = rng.standard_normal((3, n_cells**3))
    r = math.sqrt(rho) * common[:, cell] + math.sqrt(1.0 - rho) * rng.standard_normal((3, m))
    return x, r, rng.permutation(m).astype(np.int64)


def listed(x, ids, n_cells):
    starts = np.zeros(n_cells**3 + 1, dtype=np.int64)
    order = np.empty(x.shape[1], dtype=np.int64)
    cell_lists(x, ids, float(n_cells), np.array([n_cells, 0, 0, 0], dtype=np.int64),
               np.array([n_cells] * 3, dtype=np.int64), starts, order, 2)
    return starts, order


def test_the_neighbours_residual_correlation_of_a_cell_is_measured_and_independent_of_memory_order():
    """``cell_pair_sums`` over the neighbours listed in one cell recovers the within-cell correlation of a gas that
    has one (0.3) and 0 where the cells are independent, within 4 standard errors, counts ``sum_c (N_c - 1)``
    pairs, and gives the same sums, bit for bit, with the particles in another order in memory. The error: the
    products of ``pairs`` pairs, variance ``(1 + rho^2) / 3`` each (consecutive pairs share a particle but
    their ``e`` products are uncorrelated), and the cells' ``rho |C|^2 / 3``, variance ``2 rho^2 / 3`` per cell."""
    cells_per_side = 24
    for rho in (0.3, 0.0):
        x, r, ids = cell_gas(rho, cells_per_side, 6, 11)
        starts, order = listed(x, ids, cells_per_side)
        sums = cell_pair_sums(r, starts, order)
        counts = np.diff(starts)
        pairs = int(np.sum(np.maximum(counts - 1, 0)))
        assert sums[2] == pairs
        got = residual_correlation(sums[:2] / sums[2])
        error = math.sqrt((1 + rho**2) / (3 * pairs) + 2 * rho**2 / 3 / cells_per_side**3)
        assert abs(got - rho) < 4 * error, (got, rho, error)
        shuffle = np.random.default_rng(12).permutation(x.shape[1])
        starts2, order2 = listed(x[:, shuffle], ids[shuffle], cells_per_side)
        np.testing.assert_array_equal(cell_pair_sums(r[:, shuffle], starts2, order2), sums)
    assert residual_correlation([0.99, 1.0]) == RHO_LIMIT and residual_correlation([-2.0, 1.0]) == -RHO_LIMIT
    assert residual_correlation([math.nan, math.nan]) == 0.0  # no pairs yet


@pytest.mark.parametrize("setting,message", [
    (dict(frequency="gfa"), "stochastic.frequency = 'gfa' with collisions = 'csop-acceleration'"),
    (dict(estimates="cells"), "stochastic.estimates = 'cells' with collisions = 'csop-acceleration'"),
    (dict(r_fp=0.8), "stochastic.r_fp = 0.8 with collisions = 'csop-acceleration'"),
    (dict(subcells=2), "stochastic.subcells = 2 with collisions = 'csop-acceleration'"),
    (dict(residual_correlation=1.0), "stochastic.residual_correlation = 1.0: must be a number in")])
def test_settings_the_model_cannot_take_are_refused_before_any_work(setting, message):
    with pytest.raises(ValueError, match=message.replace(".", r"\.")):
        ParticleCloudConfig(name="gas", count=1000, diameter=6.56e-4, density=50.0, collisions="csop-acceleration",
                            stochastic=setting)


@pytest.mark.parametrize("model", ["csop", "sop", "pairs", "neighbour"])
def test_a_residual_correlation_is_refused_by_the_models_without_a_fluid_state_partner(model):
    with pytest.raises(ValueError, match=r"stochastic\.residual_correlation = 'cells' with collisions = "
                                         f"'{model}': only CSOP on the fluid's state"):
        ParticleCloudConfig(name="gas", count=1000, diameter=6.56e-4, density=50.0, collisions=model,
                            stochastic=dict(residual_correlation="cells"))


def test_the_collisions_of_one_sub_step_alone_are_refused_with_the_reason():
    model = COLLISION_MODELS["csop-acceleration"](seed=1)
    with pytest.raises(ValueError, match="collides only in whole fluid steps"):
        model.collide(None, 0, 0, None)


# --------------------------------------------------------------------------- the fluid's own acceleration
#: an unsteady, divergence-free flow in the unit cube [m/s]: u = U (cos(w t) sin(k y), sin(k z), sin(k x))
U, OMEGA, K = 1.0, 10.0, 2.0 * math.pi


def abc_velocity(x, y, z, t):
    return np.array([U * math.cos(OMEGA * t) * np.sin(K * y), U * np.sin(K * z), U * np.sin(K * x)])


def abc_acceleration(x, y, z, t):
    """``Du/Dt = du/dt + (u . grad) u`` of :func:`abc_velocity`, and ``du/dt`` alone [m/s^2]."""
    c, s = math.cos(OMEGA * t), math.sin(OMEGA * t)
    dudt = np.array([-U * OMEGA * s * np.sin(K * y), 0.0 * x, 0.0 * x])
    advective = np.array([U * np.sin(K * z) * U * K * c * np.cos(K * y), U * np.sin(K * x) * U * K * np.cos(K * z),
                          U * c * np.sin(K * y) * U * K * np.cos(K * x)])
    return dudt + advective, dudt


def test_the_fluid_acceleration_is_du_dt_of_an_analytic_flow_not_the_rate_at_a_fixed_point():
    """``csop-fluid-acceleration`` on the analytic flow above, 32^3 tricubic, fluid step 1e-3 s (CFL 0.03):
    its ``Du/Dt`` at heavy particles that hardly move is the flow's to the scheme's first order in ``dt``
    (``dt |d^2u/dt^2| / |Du/Dt|`` ~ 1 %) and the interpolation's ``(k dx)^3`` (< 1 %); the particle's own rate
    along its path would be ``du/dt`` alone, which differs from it by the advective term."""
    from stocoll.config.schema import ParticleCloudConfig
    from stocoll.kernels import NUMBA
    from stocoll.particles import Mover, StepContext, make_cloud

    grid, length, dt, substeps, t0, n = 32, 1.0, 1e-3, 5, 0.1, 4000
    cc = ParticleCloudConfig(name="heavy", count=n, diameter=1e-3, density=1000.0,
                             collisions="csop-fluid-acceleration",
                             stochastic=dict(start_step=10**6, lagrangian_time=1.0, seed=2))
    model = COLLISION_MODELS[cc.collisions].from_config(cc)
    cloud = make_cloud(n, length, 1e-3, 1000.0, 5, name="heavy", mover=Mover("stokes", "tricubic", "verlet"),
                       collisions=model)
    cloud.inv_tau_stokes[:] = 1e-6  # particles that hardly move: their path rate is du/dt
    axes = np.meshgrid(*(np.arange(grid) * length / grid,) * 3, indexing="ij")

    def context(step):
        u = abc_velocity(*axes, t0 + step * dt)
        return u, StepContext(u, grid / length, length, dt / substeps, substeps, step, t0 + step * dt, NUMBA)

    model.bind(cloud, length, grid, dt, substeps)
    u0, ctx = context(0)
    cloud.initialize(u0, grid / length, NUMBA)
    cloud.v[...] = 0.0
    for step in range(3):
        at = cloud.x.copy()
        cloud.advance(ctx)
        model.after_step(cloud, ctx)
        if step == 0:
            assert not np.any(model.rate_arguments()[0]), "no acceleration in the first step"
        else:
            rate = model.rate_arguments()[0]
            # the semi-Lagrangian difference is centred half a step back
            want, dudt = abc_acceleration(*at, t0 + (step - 0.5) * dt)
            rms = math.sqrt(np.mean(want**2))
            assert math.sqrt(np.mean((rate - want) ** 2)) < 0.02 * rms
            assert math.sqrt(np.mean((dudt - want) ** 2)) > 0.5 * rms  # the advective term matters here
        _, ctx = context(step + 1)


def test_a_step_without_after_step_is_refused_with_the_reason():
    from stocoll.kernels import NUMBA
    from stocoll.particles import Mover, StepContext, make_cloud

    cc = ParticleCloudConfig(name="gas", count=100, diameter=6.56e-4, density=50.0,
                             collisions="csop-fluid-acceleration", stochastic=dict(lagrangian_time=1.0))
    model = COLLISION_MODELS[cc.collisions].from_config(cc)
    cloud = make_cloud(100, 1.0, 6.56e-4, 50.0, 1, name="gas", mover=Mover("stokes", "trilinear", "verlet"),
                       collisions=model)
    u = np.zeros((3, 8, 8, 8))
    model.bind(cloud, 1.0, 8, 1e-3, 2)
    cloud.initialize(u, 8.0, NUMBA)
    cloud.advance(StepContext(u, 8.0, 1.0, 5e-4, 2, 0, 0.0, NUMBA))
    with pytest.raises(RuntimeError, match="must call the model's after_step"):
        cloud.advance(StepContext(u, 8.0, 1.0, 5e-4, 2, 1, 1e-3, NUMBA))
