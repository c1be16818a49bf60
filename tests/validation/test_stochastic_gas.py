"""Stochastic collision models without fluid: particles with prescribed Gaussian velocities.

With no drag the velocities change only by collisions. Kinetic theory for the
partner models (per-component variance ``sigma^2``, number density ``n``, g0 = 1):

- SOP with correlation ``R_pp``: ``w = v1 - v2`` is Gaussian with per-component
  variance ``sigma_w^2 = 2 sigma^2 (1 - R_pp)``, so ``<|w|> = sqrt(8/pi) sigma_w``
  and the LFA frequency is ``pi d^2 n <|w|>`` (Eq. 36 averaged); for ``R_pp = 0``
  this is Eq. 42 (Eq. 45 with ``R_fp = 0``), the GFA frequency.
- Counting at most one collision per sub-step ``dt`` with ``P = 1 - exp(-f dt)``
  (Eq. 46) makes the measured rate ``E[P]/dt``; the tests compare with that exact
  expectation (Poisson error) and with ``f`` itself (difference ``f dt / 2``).
- With ``e_c = 1`` the partner is drawn from the real particle's own
  distribution, so the energy is conserved on average and the Maxwellian
  persists; with ``e_c < 1`` a real particle loses ``(1 - e^2)/4 (w.k)^2`` per
  collision on average (the same as either partner of a DPS pair).
"""

import math

import numpy as np
import pytest
from scipy import stats

from stocoll.collisions import COLLISION_MODELS
from stocoll.config.schema import ParticleCloudConfig
from stocoll.kernels import NUMBA
from stocoll.particles import Mover, StepContext, make_cloud
from stocoll.statistics.collisions import CollisionStatistics

L, D, N, SIGMA = 1.0, 0.01, 100_000, 1.0
DT, SUBSTEPS, GRID = 1e-3, 10, 32


def run_gas(model="sop", frequency="gfa", r_pp=0.0, steps=20, restitution=1.0, number_density="global", seed=1,
            window=0.01, per_step=None, dt=DT, substeps=SUBSTEPS, weight=1.0):
    cc = ParticleCloudConfig(name="gas", count=N, diameter=D, density=1000.0, collisions=model,
                             restitution=restitution,
                             stochastic=dict(frequency=frequency, number_density=number_density,
                                             rpp_model="constant", rpp=r_pp, lagrangian_time=1.0, seed=seed,
                                             estimates_window=window, weight=weight))
    cloud, sc, stats_, advance = free_gas(cc, seed, SIGMA * np.random.default_rng(seed).standard_normal((3, N)), dt,
                                          substeps)
    e0 = float(np.sum(cloud.v**2))
    q = []
    for step in range(steps):
        advance(step)
        q.append(sc.inputs()["model_q_p2"])
        if per_step is not None:
            per_step.append(stats_.total)
    return cloud, sc, stats_, e0, np.array(q)


def free_gas(cc, seed, velocities, dt, substeps):
    """A cloud of ``cc`` in free flight (no fluid) with its collision model; ``advance(step)`` one step."""
    sc = COLLISION_MODELS[cc.collisions].from_config(cc)
    cloud = make_cloud(N, L, D, 1000.0, seed, name="gas", mover=Mover("stokes", "trilinear", "verlet"),
                       collisions=sc)
    cloud.inv_tau_stokes[:] = 0.0  # no fluid: free flight between collisions
    cloud.re_coef[:] = 0.0
    cloud.v[...] = velocities
    stats_ = CollisionStatistics(participants=1)
    sc.bind(cloud, L, GRID, dt, substeps)
    sc.initialize(cloud, NUMBA)
    u = np.zeros((3, GRID, GRID, GRID))

    def advance(step):
        for r in cloud.advance(StepContext(u, GRID / L, L, dt / substeps, substeps, step, step * dt, NUMBA)):
            stats_.add_records(r.v1, r.v2, r.k, r.f1, r.f2, r.count, r.time)

    return cloud, sc, stats_, advance


def measured_frequency(st, steps):
    return st.total / (N * steps * DT)


def sigma_now(cloud):
    return math.sqrt(np.mean(cloud.v**2))


def test_gfa_frequency_is_eq45():
    steps = 20
    cloud, sc, st, e0, q = run_gas("sop", "gfa", 0.0, steps)
    sigma = math.sqrt(2 * np.mean(q) / 3)  # the model's input, from the cloud on-line
    n = (N - 1) / L**3
    f45 = 4 * math.sqrt(math.pi) * D**2 * n * sigma  # Eq. 45 with R_fp = 0 (Eq. 42), g0 = 1
    dtp = DT / SUBSTEPS
    expected = -math.expm1(-f45 * dtp) / dtp
    f = measured_frequency(st, steps)
    assert st.total > 50_000
    assert f == pytest.approx(expected, rel=4 / math.sqrt(st.total))
    assert f == pytest.approx(f45, rel=4 / math.sqrt(st.total) + f45 * dtp / 2)


@pytest.mark.parametrize("r_pp,number_density", [(0.0, "global"), (0.5, "global"), (0.0, "local")])
def test_lfa_frequency_is_pi_d2_n_mean_w(r_pp, number_density):
    steps = 20
    cloud, sc, st, e0, q = run_gas("sop", "lfa", r_pp, steps, number_density=number_density)
    sigma = math.sqrt(2 * np.mean(q) / 3)
    n = (N - 1) / L**3
    sigma_w = math.sqrt(2 * sigma**2 * (1 - r_pp))
    mean_w = math.sqrt(8 / math.pi) * sigma_w
    kinetic = math.pi * D**2 * n * mean_w
    dtp = DT / SUBSTEPS
    kappa = math.pi * D**2 * n * dtp
    # exact expectation of the per-sub-step probability over the Maxwell distribution of |w|
    expected = stats.chi(3, scale=sigma_w).expect(lambda w: -np.expm1(-kappa * w)) / dtp
    f = measured_frequency(st, steps)
    tol = 4 / math.sqrt(st.total)
    if number_density == "local":  # Poisson counts of ~82 others per 3x3x3 block: mean unbiased, widen a little
        tol *= 1.5
    assert f == pytest.approx(expected, rel=tol)
    assert f == pytest.approx(kinetic, rel=tol + kinetic * dtp)
    # the LFA picks partners in proportion to |w|: mean |w| of colliding pairs is <w^2>/<w> = 3 sigma_w / sqrt(8/pi)
    pairs = st.sums[8]
    assert st.sums[0] / pairs == pytest.approx(3 * sigma_w / math.sqrt(8 / math.pi), rel=0.02)


def test_gfa_colliding_pairs_are_unweighted():
    cloud, sc, st, e0, q = run_gas("sop", "gfa", 0.0, 10)
    sigma_w = math.sqrt(2) * math.sqrt(2 * np.mean(q) / 3)
    assert st.sums[0] / st.sums[8] == pytest.approx(math.sqrt(8 / math.pi) * sigma_w, rel=0.02)
    # b^2 of the generated impact points uniform on [0, 1] (Fig. 4)
    h = st.h_b2
    assert stats.chisquare(h).pvalue > 1e-4


@pytest.mark.parametrize("model,frequency", [("sop", "gfa"), ("sop", "lfa"), ("csop", "lfa")])
def test_elastic_collisions_conserve_energy_on_average_and_keep_maxwellian(model, frequency):
    steps = 30
    cloud, sc, st, e0, q = run_gas(model, frequency, 0.3, steps)
    assert st.total > 50_000  # each particle collided about once or more
    # a collision changes |v1|^2 by a zero-mean amount of variance ~ sigma^4 x O(10): bound from the count
    de = float(np.sum(cloud.v**2)) - e0
    assert abs(de) < 5 * math.sqrt(st.total) * 3 * SIGMA**2, (de, e0)
    assert abs(de / e0) < 0.01
    for comp in range(3):
        z = cloud.v[comp] / sigma_now(cloud)
        assert stats.kstest(z, "norm").pvalue > 1e-4


def loss_per_collision(e, m=2_000_000, seed=5):
    """Mean and spread of the change of |v1|^2 in one LFA collision, unit sigma, by Monte Carlo of the model:
    v1, v2 independent standard Gaussians (SOP, R_pp = 0), pairs weighted by |w|, impact point uniform."""
    rng = np.random.default_rng(seed)
    w = rng.standard_normal((3, m)) * math.sqrt(2)
    s = rng.standard_normal((3, m)) * math.sqrt(2)  # v1 + v2, independent of w for equal variances
    wabs = np.linalg.norm(w, axis=0)
    keep = rng.random(m) * wabs.max() < wabs  # |w|-weighted acceptance
    w, s, wabs = w[:, keep], s[:, keep], wabs[keep]
    beta = rng.random(wabs.size)
    # only w.k and v1.k matter: k.w^ = sqrt(1 - beta); the rest of k is uniform around w^
    u = rng.standard_normal((3, wabs.size))
    what = w / wabs
    u -= np.sum(u * what, axis=0) * what
    u /= np.linalg.norm(u, axis=0)
    k = np.sqrt(1 - beta) * what + np.sqrt(beta) * u
    wk = np.sum(w * k, axis=0)
    v1k = 0.5 * (np.sum(s * k, axis=0) + wk)
    g = 0.5 * (1 + e) * wk
    de = -2 * g * v1k + g * g
    return de.mean(), de.std()


def test_inelastic_real_particle_loses_quarter_of_one_minus_e2_wk2():
    e = 0.8
    totals = []
    # one sub-step per step and a window shorter than a step: the model's sigma_p follows the cooling gas
    # within one sub-step (a partner hotter than the real particles would bias the loss)
    cloud, sc, st, e0, q = run_gas("sop", "lfa", 0.0, 100, restitution=e, window=DT / 100, per_step=totals,
                                   dt=DT / SUBSTEPS, substeps=1)
    de = float(np.sum(cloud.v**2)) - e0
    mean, spread = loss_per_collision(e)
    # theory: <(w.k)^2>_coll = <|w|^3>/<|w|>/2 = 2 sigma_w^2 = 4 sigma^2, mean change -(1 - e^2)/4 of it
    assert mean == pytest.approx(-(1 - e**2), rel=0.01)
    counts = np.diff(np.concatenate([[0], totals]))
    sig2 = 2 * q / 3
    expected = mean * np.sum(counts * sig2)
    error = spread * math.sqrt(np.sum(counts * sig2**2))  # independent collisions
    assert abs(de - expected) < 4 * error, (de, expected, error)
    assert abs(de - expected) < 0.1 * abs(expected)


def test_results_do_not_depend_on_the_thread_count():
    import numba

    out = []
    for t in (1, 2):
        numba.set_num_threads(min(t, numba.config.NUMBA_NUM_THREADS))
        cloud, sc, st, e0, q = run_gas("csop", "lfa", 0.3, 3)
        out.append((cloud.v.copy(), st.total, st.h_w.copy()))
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert np.array_equal(out[0][0], out[1][0]) and out[0][1] == out[1][1]
    assert np.array_equal(out[0][2], out[1][2])


def test_per_cell_estimates_draw_partners_from_the_local_statistics():
    """Cold gas (sigma = 1) in x < L/2, hot (sigma = 2) beside it; SOP-GFA, R_pp = 0, e_c = 1.

    With one global sigma_p the partners of the cold half are too hot and heat it (and cool the hot half);
    with per-cell estimates (2 cells per side) each half keeps its energy within the statistical error."""
    result = {}
    for mode in ("global", "cells"):
        cc = ParticleCloudConfig(name="gas", count=N, diameter=D, density=1000.0, collisions="sop",
                                 stochastic=dict(frequency="gfa", rpp_model="constant", rpp=0.0, lagrangian_time=1.0,
                                                 estimates=mode, estimate_cells=2, seed=3))
        x = make_cloud(N, L, D, 1000.0, 3).x
        cold = x[0] < L / 2
        cloud, sc, st, advance = free_gas(cc, 3, np.random.default_rng(3).standard_normal((3, N))
                                          * np.where(cold, 1.0, 2.0), DT, SUBSTEPS)
        e0 = np.sum(cloud.v[:, cold] ** 2)
        for step in range(5):
            advance(step)
        # the same particles (not re-sorted here); free flight moves them 1 % of the box
        result[mode] = (np.sum(cloud.v[:, cold] ** 2) - e0) / e0, st.total, e0
    rel_global, _, _ = result["global"]
    rel_cells, total, e0 = result["cells"]
    # noise: a collision changes |v1|^2 by a zero-mean amount of spread < 3 sigma^2 (sigma = 1 here),
    # over fewer than `total` collisions in the cold half; 4 sigma
    assert abs(rel_cells) < 4 * 3 * math.sqrt(total) / e0, result
    assert rel_global > 0.2  # heated by the hot partners of the global estimate (measured +43 %)


@pytest.mark.parametrize("frequency,number_density", [("gfa", "global"), ("lfa", "local")])
def test_parcels_scale_the_partner_number_density(frequency, number_density):
    """weight = 3: each computational particle stands for three, so n_p (and f_c) triple."""
    w, steps = 3.0, 10
    cloud, sc, st, e0, q = run_gas("sop", frequency, 0.0, steps, number_density=number_density, weight=w)
    sigma = math.sqrt(2 * np.mean(q) / 3)
    n = w * (N - 1) / L**3  # partners: the other parcels, each of w real particles
    f45 = 4 * math.sqrt(math.pi) * D**2 * n * sigma  # = pi d^2 n <|w|> for R_pp = 0
    dtp = DT / SUBSTEPS
    f = measured_frequency(st, steps)
    tol = 4 / math.sqrt(st.total) * (1.5 if number_density == "local" else 1.0)
    assert f == pytest.approx(f45, rel=tol + f45 * dtp)
