"""The neighbour model (``collisions = 'neighbour'``) on a gas without fluid: real partners sample the
collisions of a hard-sphere gas.

Particles at random non-overlapping positions with independent Maxwellian velocities (per-component
variance ``sigma^2``), no drag. A particle of the 3x3x3 block of ``N_b`` entries draws one of them and
collides with probability ``1 - exp(-kappa N_b |w|)``, ``kappa = pi d^2 dt / V_b``; drawing itself is no
collision. So per sub-step ``P = E[(N_b - 1)/N_b (1 - exp(-kappa N_b |w|))]`` over ``N_b - 1`` others
(Poisson of mean ``lambda = (N - 1) V_b / V``, less the correlation hole of non-overlapping spheres,
``S(0) - 1`` with Carnahan–Starling's ``S(0) = (1 - alpha)^4 / (1 + 4 alpha + 4 alpha^2 - 4 alpha^3 +
alpha^4)``) and over ``|w|`` (Maxwell of ``sigma_w^2 = 2 sigma^2``). The pairs are those of a hard-sphere gas
in molecular chaos: ``|w|``-weighted independent Maxwellians, ``R_pp = -1/7`` and mean ``|w|`` ``1.5
sqrt(pi) sigma`` (as DPS, ``test_hard_sphere_gas.py``), and the energy is kept on average.

Up to one bias of the one-sided update: a particle takes its partner's normal velocity and the partner
keeps it, so the two are correlated afterwards, and in a gas whose particles stay in their block (here
they move a cell in the whole run) a later pick of the same partner, about ``1/N_b`` of them, meets a
correlated one. Measured (three seeds, 20–30 steps): ``R_pp`` above -1/7 by 2.6–3.7 of its standard
error and mean ``|w|`` 0.25–0.6 % low with ``N_b`` about 82; 1.0 standard error and 0.15 % with the
block eight times larger. The pair statistics are held to their standard errors plus ``1/N_b``.
"""

import copy
import math

import numpy as np
import pytest
from scipy import stats
from test_stochastic_gas import DT, GRID, SIGMA, SUBSTEPS, D, L, N, free_gas

from stocoll.config.schema import ParticleCloudConfig

STEPS = 20


def config(**stochastic):
    return ParticleCloudConfig(name="gas", count=N, diameter=D, density=1000.0, collisions="neighbour",
                               stochastic=dict(rpp_model="constant", rpp=0.0, lagrangian_time=1.0, seed=1,
                                               **stochastic))


@pytest.fixture(scope="module")
def gas():
    v0 = SIGMA * np.random.default_rng(1).standard_normal((3, N))
    cloud, sc, st, advance = free_gas(config(), 1, v0.copy(), DT, SUBSTEPS)
    e0 = float(np.sum(cloud.v**2))
    for step in range(STEPS):
        advance(step)
    return cloud, st, v0, e0


def test_the_frequency_is_the_local_kinetic_rate(gas):
    cloud, st, v0, _ = gas
    sigma = math.sqrt(np.mean(v0**2))
    dtp = DT / SUBSTEPS
    vb = 27 * (L / GRID) ** 3
    alpha = N * math.pi * D**3 / 6 / L**3
    s0 = (1 - alpha) ** 4 / (1 + 4 * alpha + 4 * alpha**2 - 4 * alpha**3 + alpha**4)
    lam = (N - 1) * vb / L**3 + (s0 - 1)  # others in the block around a particle
    k = np.arange(int(lam + 12 * math.sqrt(lam)))
    kappa = math.pi * D**2 * dtp / vb
    chi = stats.chi(3, scale=math.sqrt(2) * sigma)
    accept = np.array([chi.expect(lambda w, kk=kk: -np.expm1(-kappa * (kk + 1) * w)) for kk in k])
    expected = np.sum(stats.poisson.pmf(k, lam) * k / (k + 1) * accept) / dtp
    f = st.total / (N * STEPS * DT)
    assert st.total > 100_000
    assert f == pytest.approx(expected, rel=4 / math.sqrt(st.total))
    # and the LFA's g0 pi d^2 n <|w|> (Eq. 36 averaged) up to f dt
    kinetic = math.pi * D**2 * (N - 1) / L**3 * math.sqrt(8 / math.pi) * math.sqrt(2) * sigma
    assert f == pytest.approx(kinetic, rel=4 / math.sqrt(st.total) + kinetic * dtp + abs(s0 - 1) / lam)


def test_colliding_pairs_are_those_of_a_hard_sphere_gas(gas):
    cloud, st, v0, _ = gas
    sigma = math.sqrt(np.mean(v0**2))
    out = copy.deepcopy(st).compute(N, STEPS * DT, L**3, D, 1.5 * sigma**2, 0.0)
    n = st.sums[8]
    block = (N - 1) * 27 * (L / GRID) ** 3 / L**3  # others in a block: the one-sided update's bias, 1/N_b
    assert out["r_pp"] == pytest.approx(-1 / 7, abs=4 / math.sqrt(n) + 1 / block)
    # |w|-weighted Maxwell of scale s = sqrt(2) sigma: mean 3 s / sqrt(8/pi), standard deviation 0.683 s
    s = math.sqrt(2) * sigma
    mean_w = 1.5 * math.sqrt(math.pi) * sigma
    assert out["mean_relative_velocity"] == pytest.approx(mean_w, abs=4 * 0.683 * s / math.sqrt(n) + mean_w / block)
    assert stats.chisquare(st.h_b2).pvalue > 1e-4  # impact points uniform on the cross-section


def test_the_energy_is_kept_and_the_velocities_stay_maxwellian(gas):
    cloud, st, v0, e0 = gas
    de = float(np.sum(cloud.v**2)) - e0
    assert abs(de) < 5 * math.sqrt(st.total) * 3 * SIGMA**2
    assert abs(st.budget[1]) < 5 * math.sqrt(st.budget[2]) * 3 * SIGMA**2  # S_p of the records: zero on average
    for comp in range(3):
        z = cloud.v[comp] / math.sqrt(np.mean(cloud.v**2))
        assert stats.kstest(z, "norm").pvalue > 1e-4


@pytest.mark.parametrize("setting,message", [
    (dict(frequency="gfa"), "stochastic.frequency = 'gfa' with collisions = 'neighbour'"),
    (dict(number_density="global"), "stochastic.number_density = 'global'"),
    (dict(weight=5.0), "stochastic.weight = 5.0"),
    (dict(estimates="cells"), "stochastic.estimates = 'cells'")])
def test_settings_the_neighbour_model_cannot_take_are_refused(setting, message):
    with pytest.raises(ValueError, match=message.replace(".", r"\.")):
        config(**setting)
