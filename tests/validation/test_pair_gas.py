"""The pair model (``collisions = 'pairs'``) on a gas without fluid: random pairs of each grid cell collide as
real pairs.

Particles at uniform random positions (the model does not need them apart) with independent Maxwellian
velocities (per-component variance ``sigma^2 = 1``), no drag. A particle of a cell of ``N_c`` particles is in
a pair with probability ``q = 2 floor(N_c/2) / N_c`` and its pair collides with probability ``1 - exp(-kappa
(N_c - 1) |w| / q)``, ``kappa = pi d^2 dt / dx^3``; ``N_c - 1`` is Poisson of mean ``lambda = (N - 1) dx^3 /
L^3``, ``|w|`` Maxwell of ``sigma_w^2 = 2``. So the rate per particle is that exact expectation, and the LFA's
``pi d^2 n <|w|>`` (Eq. 36) up to ``f dt``. Both partners are updated: momentum is kept in every collision,
the energy too (``e_c = 1``), and the pairs are those of a hard-sphere gas in molecular chaos
(``R_pp = -1/7``, mean ``|w|`` ``1.5 sqrt(pi) sigma``).
"""

import copy
import math

import numpy as np
import pytest
from scipy import stats
from test_stochastic_gas import DT, GRID, SUBSTEPS, D, L, N

from stocoll.collisions import COLLISION_MODELS
from stocoll.config.schema import ParticleCloudConfig
from stocoll.kernels import NUMBA
from stocoll.particles import Mover, StepContext, make_cloud
from stocoll.statistics.collisions import CollisionStatistics

STEPS = 20


def config(**stochastic):
    return ParticleCloudConfig(name="gas", count=N, diameter=D, density=1000.0, collisions="pairs",
                               stochastic=dict(rpp_model="constant", rpp=0.0, lagrangian_time=1.0, seed=1,
                                               **stochastic))


def gas_cloud(**stochastic):
    """The gas of the pair model with the ``stochastic`` settings, bound and ready to advance."""
    sc = COLLISION_MODELS["pairs"].from_config(config(**stochastic))
    cloud = make_cloud(N, L, D, 1000.0, 1, name="gas", mover=Mover("stokes", "trilinear", "verlet"), collisions=sc)
    rng = np.random.default_rng(1)
    cloud.x[...] = rng.random((3, N)) * L
    cloud.inv_tau_stokes[:] = 0.0
    cloud.re_coef[:] = 0.0
    cloud.v[...] = rng.standard_normal((3, N))
    sc.bind(cloud, L, GRID, DT, SUBSTEPS)
    sc.initialize(cloud, NUMBA)
    return cloud


AT_REST = np.zeros((3, GRID, GRID, GRID))  # no fluid


def gas_step(cloud, step):
    """One fluid step of the gas (no fluid): its collision records."""
    return cloud.advance(StepContext(AT_REST, GRID / L, L, DT / SUBSTEPS, SUBSTEPS, step, step * DT, NUMBA))


def run(**stochastic):
    cloud = gas_cloud(**stochastic)
    st = CollisionStatistics(participants=2)
    p0, e0 = cloud.v.sum(axis=1), float(np.sum(cloud.v**2))
    for step in range(STEPS):
        for r in gas_step(cloud, step):
            st.add_records(r.v1, r.v2, r.k, r.f1, r.f2, r.count, r.time, factors=r.factors)
    return cloud, st, p0, e0


@pytest.fixture(scope="module")
def gas():
    return run()


def expected_rate(g0: float = 1.0, subcells: int = 1, every: int = 1, acceptance: str = "poisson") -> float:
    """The algorithm's exact rate per particle [1/s]: Poisson counts of the others in a collision cell (of side
    ``dx / subcells``), the chance to be in a pair, the Maxwell average of the acceptance (``1 - exp(-x)``, or
    ``min(1, x)`` with ``acceptance = 'linear'``) with ``kappa`` scaled by ``g0``, over the collision time step
    of ``every`` pushes."""
    dtc = every * DT / SUBSTEPS
    vc = (L / (GRID * subcells)) ** 3
    lam = (N - 1) * vc / L**3
    chi = stats.chi(3, scale=math.sqrt(2))
    kappa = g0 * math.pi * D**2 * dtc / vc
    accept = (lambda x: -np.expm1(-x)) if acceptance == "poisson" else (lambda x: np.minimum(x, 1.0))
    p = 0.0
    for others in range(1, int(lam + 15 * math.sqrt(lam))):
        nc = others + 1
        q = 2 * (nc // 2) / nc
        p += stats.poisson.pmf(others, lam) * q * chi.expect(lambda w: accept(kappa * others / q * w))
    return p / dtc


def test_the_frequency_is_the_cell_kinetic_rate(gas):
    cloud, st, _, _ = gas
    dtp = DT / SUBSTEPS
    f = 2 * st.total / (N * STEPS * DT)  # two particles collide in a pair's collision
    assert st.total > 50_000
    assert f == pytest.approx(expected_rate(), rel=4 / math.sqrt(2 * st.total))
    kinetic = math.pi * D**2 * (N - 1) / L**3 * math.sqrt(8 / math.pi) * math.sqrt(2)
    assert f == pytest.approx(kinetic, rel=4 / math.sqrt(2 * st.total) + kinetic * dtp)


def test_the_enskog_factor_raises_the_rate_to_the_dense_gas_rate():
    """With ``g0 = "carnahan_starling"`` the acceptance carries Enskog's factor for the excluded volume of a
    dense hard-sphere gas, ``g_CS = (1 - alpha/2)/(1 - alpha)^3`` at the cloud's volume fraction (1.14 here):
    the rate is the algorithm's expectation with that factor, within 4 standard errors, and so the dense
    gas's kinetic rate ``g_CS pi d^2 n <|w|>``, not the dilute one."""
    _, st, _, _ = run(g0="carnahan_starling")
    alpha = N * math.pi * D**3 / 6 / L**3
    g_cs = (1 - alpha / 2) / (1 - alpha) ** 3
    f = 2 * st.total / (N * STEPS * DT)
    tol = 4 / math.sqrt(2 * st.total)
    assert g_cs > 1 + 10 * tol  # the factor is resolved
    assert f == pytest.approx(expected_rate(g_cs), rel=tol)
    kinetic = g_cs * math.pi * D**2 * (N - 1) / L**3 * math.sqrt(8 / math.pi) * math.sqrt(2)
    assert f == pytest.approx(kinetic, rel=tol + kinetic * DT / SUBSTEPS)


@pytest.mark.parametrize("subcells,lists,pairing", [(2, "auto", "random"), (1, "push", "random"),
                                                    (1, "push", "nearest"), (1, "push", "closest")])
def test_subcells_keep_the_kinetic_rate(subcells, lists, pairing):
    """With ``subcells = 2`` the pairs are of cells of side ``dx / 2``, eight times fewer particles each (0.38
    on average here, so most particles have no partner in a sub-step): the acceptance is raised by the
    cell's smaller volume, and the rate is again the algorithm's expectation and the LFA's kinetic rate,
    within 4 standard errors. So it is in grid cells listed after every push (``lists = 'push'``), and with
    each particle paired with its nearest in turn (``pairing = 'nearest'``) or the closest two first
    (``'closest'``): the pairs are chosen by the positions alone, which molecular chaos leaves independent of
    the velocities."""
    _, st, _, _ = run(subcells=subcells, lists=lists, pairing=pairing)
    f = 2 * st.total / (N * STEPS * DT)
    tol = 4 / math.sqrt(2 * st.total)
    assert st.total > 50_000
    assert f == pytest.approx(expected_rate(1.0, subcells), rel=tol)
    kinetic = math.pi * D**2 * (N - 1) / L**3 * math.sqrt(8 / math.pi) * math.sqrt(2)
    assert f == pytest.approx(kinetic, rel=tol + 8 * kinetic * DT / SUBSTEPS)


KINETIC = math.pi * D**2 * (N - 1) / L**3 * math.sqrt(8 / math.pi) * math.sqrt(2)  # pi d^2 n <|w|> [1/s]


@pytest.mark.parametrize("every", [5, 10])
def test_a_longer_collision_step_with_linear_acceptance_keeps_the_kinetic_rate(every):
    """With ``collide_every = k`` the pairs collide after every ``k``-th push over ``dt_c = k dt_p``; with
    ``acceptance = 'linear'`` (``P = min(1, x)``, here ``x <= 1`` but for a vanishing tail) the mean
    collisions of a pass are ``f dt_c``: the rate is the algorithm's expectation and the kinetic rate
    ``pi d^2 n <|w|>`` itself within 4 standard errors, with no allowance for the step."""
    _, st, _, _ = run(lists="push", pairing="nearest", collide_every=every, acceptance="linear")
    f = 2 * st.total / (N * STEPS * DT)
    tol = 4 / math.sqrt(2 * st.total)
    assert st.total > 50_000
    assert f == pytest.approx(expected_rate(every=every, acceptance="linear"), rel=tol)
    assert f == pytest.approx(KINETIC, rel=tol)


def test_a_longer_collision_step_with_poisson_acceptance_falls_short_as_predicted():
    """With ``P = 1 - exp(-x)`` (Eq. 46) and the pairs once per fluid step (``collide_every = 10``) the rate is
    the algorithm's expectation within 4 standard errors, and below the kinetic rate by more than 4 of them:
    the shortfall, ``<x^2> / (2 <x>)`` to first order, that the linear acceptance does not have."""
    _, st, _, _ = run(lists="push", collide_every=10)
    f = 2 * st.total / (N * STEPS * DT)
    tol = 4 / math.sqrt(2 * st.total)
    expected = expected_rate(every=10)
    assert f == pytest.approx(expected, rel=tol)
    assert expected < KINETIC * (1 - 2 * tol)
    assert f < KINETIC * (1 - tol)


def test_the_pairs_collide_after_every_kth_push_only():
    """A fluid step of ten pushes with ``collide_every = 5`` collides its pairs twice (two sets of records), and
    with ``collide_every = 1`` ten times."""
    for every, passes in ((5, 2), (1, 10)):
        records = gas_step(gas_cloud(lists="push", collide_every=every), 0)
        assert len(records) == passes
        assert all(r.count > 0 for r in records)


def test_a_collision_step_that_does_not_divide_the_fluid_step_is_refused():
    from stocoll.config.schema import SimulationConfig

    cloud = dict(name="gas", count=1000, diameter=D, density=1000.0, collisions="pairs",
                 stochastic=dict(collide_every=3))
    with pytest.raises(ValueError, match=r"stochastic\.collide_every = 3 does not divide "
                                         r"numerics\.particle_substeps = 10.*allowed: 1, 2, 5, 10"):
        SimulationConfig(particles=[cloud])
    sc = COLLISION_MODELS["pairs"].from_config(config(collide_every=4))
    cloud = make_cloud(N, L, D, 1000.0, 1, name="gas", mover=Mover("stokes", "trilinear", "verlet"), collisions=sc)
    with pytest.raises(ValueError, match=r"collide_every = 4 does not divide the 10 particle sub-steps"):
        sc.bind(cloud, L, GRID, DT, SUBSTEPS)


@pytest.mark.parametrize("subcells", [1, 2, 3])
def test_the_partners_are_of_one_collision_cell(subcells):
    """Every pair is of one cell of side ``dx / subcells``, and every crowded cell gives ``floor(N_c / 2)``
    pairs. The velocities are set to the positions and every pair is made to collide, so a record's two
    velocities say where its two particles are."""
    sc = COLLISION_MODELS["pairs"].from_config(config(subcells=subcells))
    cloud = make_cloud(N, L, D, 1000.0, 1, name="gas", mover=Mover("stokes", "trilinear", "verlet"), collisions=sc)
    cloud.x[...] = np.random.default_rng(3).random((3, N)) * L
    cloud.v[...] = cloud.x
    sc.bind(cloud, L, GRID, DT, SUBSTEPS)
    sc._lists(cloud.x, cloud.ids, NUMBA, None, N)
    sc._ensure_pair_capacity(1.0)
    NUMBA.collide_pairs(cloud.x, cloud.v, cloud.uf, cloud.ids, sc.order, *sc.runs, sc.nruns, 1e12, 1.0, sc.key, 0,
                        0, 0, 0, L, sc.work, sc.pair_records, sc.pair_count, sc.pair_capacity)
    rec = sc._pair_records(0.0)
    cells = np.floor(np.concatenate([rec.v1, rec.v2], axis=1) * GRID * subcells / L).astype(int)
    ravel = np.ravel_multi_index(tuple(cells), (GRID * subcells,) * 3)
    first, second = np.split(ravel, 2)
    assert np.array_equal(first, second)
    counts = np.bincount(np.ravel_multi_index(tuple(np.floor(cloud.x * GRID * subcells / L).astype(int)),
                                              (GRID * subcells,) * 3))
    assert rec.count == int(np.sum(counts // 2)) == rec.v1.shape[1]


def test_nearest_pairing_pairs_each_in_turn_with_its_nearest():
    """With ``pairing = 'nearest'`` and every pair made to collide (the velocities set to the positions, so a
    record says where its two particles are): each cell of ``N_c`` still gives ``floor(N_c / 2)`` pairs of
    its own; in a cell of three the pair is never the farthest two (the first of the shuffled order takes
    the nearer of the other two), which random pairs are in a third of such cells; and the pairs are nearer
    than random pairs of the same cells, the mean square distance at most 0.8 of theirs (0.70 here). With
    ``'closest'`` the pair of a cell of three is always its closest two, and the pairs nearer still than
    with ``'nearest'``."""
    def pairs(pairing):
        sc = COLLISION_MODELS["pairs"].from_config(config(pairing=pairing))
        cloud = make_cloud(N, L, D, 1000.0, 1, name="gas", mover=Mover("stokes", "trilinear", "verlet"),
                           collisions=sc)
        cloud.x[...] = np.random.default_rng(3).random((3, N)) * L
        cloud.v[...] = cloud.x
        sc.bind(cloud, L, GRID, DT, SUBSTEPS)
        sc._lists(cloud.x, cloud.ids, NUMBA, None, N)
        sc._ensure_pair_capacity(1.0)
        NUMBA.collide_pairs(cloud.x, cloud.v, cloud.uf, cloud.ids, sc.order, *sc.runs, sc.nruns, 1e12, 1.0, sc.key,
                            0, 0, sc.pairing, 0, L, sc.work, sc.pair_records, sc.pair_count, sc.pair_capacity)
        rec = sc._pair_records(0.0)
        return cloud.x, rec.v1, rec.v2

    x, a, b = pairs("nearest")
    _, ra, rb = pairs("random")
    _, ca, cb = pairs("closest")
    cell = lambda p: np.ravel_multi_index(tuple(np.floor(p * GRID / L).astype(int)), (GRID,) * 3)
    assert np.array_equal(cell(a), cell(b))
    counts = np.bincount(cell(x), minlength=GRID**3)
    assert a.shape[1] == int(np.sum(counts // 2))
    for first, second, farthest_share, closest_share in ((a, b, 0.0, 2 / 3), (ra, rb, 1 / 3, 1 / 3),
                                                          (ca, cb, 0.0, 1.0)):
        of_three = counts[cell(first)] == 3
        inside = x[:, counts[cell(x)] == 3]
        order = np.argsort(cell(inside), kind="stable")
        tri = inside[:, order].reshape(3, -1, 3)  # (component, cell, particle), cells in index order
        sides = np.stack([np.sum((tri[:, :, i] - tri[:, :, j]) ** 2, axis=0) for i, j in ((0, 1), (0, 2), (1, 2))])
        pair_cells = np.argsort(cell(first[:, of_three]), kind="stable")
        r2 = np.sum((first[:, of_three] - second[:, of_three]) ** 2, axis=0)[pair_cells]
        share = float(np.mean(r2 >= sides.max(axis=0)))
        closest = float(np.mean(r2 <= sides.min(axis=0)))
        m = r2.size
        assert m > 500
        assert share == pytest.approx(farthest_share, abs=4 * math.sqrt(1 / 3 * 2 / 3 / m) + 1e-12)
        assert closest == pytest.approx(closest_share, abs=4 * math.sqrt(1 / 3 * 2 / 3 / m) + 1e-12)
    near = np.mean(np.sum((a - b) ** 2, axis=0))
    rand = np.mean(np.sum((ra - rb) ** 2, axis=0))
    closest = np.mean(np.sum((ca - cb) ** 2, axis=0))
    assert near < 0.8 * rand
    assert closest < near


def test_every_collision_keeps_momentum_and_energy(gas):
    cloud, st, p0, e0 = gas
    np.testing.assert_allclose(cloud.v.sum(axis=1), p0, rtol=0, atol=1e-9 * math.sqrt(N))
    assert float(np.sum(cloud.v**2)) == pytest.approx(e0, rel=1e-12)
    assert st.budget[1] == 0.0  # the pairs' energy change in closed form: exactly zero
    for comp in range(3):
        assert stats.kstest(cloud.v[comp] / math.sqrt(np.mean(cloud.v**2)), "norm").pvalue > 1e-4


def test_colliding_pairs_are_those_of_a_hard_sphere_gas(gas):
    cloud, st, _, _ = gas
    out = copy.deepcopy(st).compute(N, STEPS * DT, L**3, D, 1.5, 0.0)
    n = st.sums[8]
    assert out["r_pp"] == pytest.approx(-1 / 7, abs=4 / math.sqrt(n))
    # |w|-weighted Maxwell of scale sqrt(2): mean 1.5 sqrt(pi), standard deviation 0.683 sqrt(2)
    assert out["mean_relative_velocity"] == pytest.approx(1.5 * math.sqrt(math.pi),
                                                          abs=4 * 0.683 * math.sqrt(2) / math.sqrt(n))
    assert stats.chisquare(st.h_b2).pvalue > 1e-4


@pytest.mark.parametrize("setting,message", [
    (dict(frequency="gfa"), "stochastic.frequency = 'gfa' with collisions = 'pairs'"),
    (dict(number_density="global"), "stochastic.number_density = 'global'"),
    (dict(weight=2.0), "stochastic.weight = 2.0")])
def test_settings_the_pair_model_cannot_take_are_refused(setting, message):
    with pytest.raises(ValueError, match=message.replace(".", r"\.")):
        config(**setting)


@pytest.mark.parametrize("collisions", ["sop", "csop", "neighbour"])
@pytest.mark.parametrize("setting,shown", [(dict(subcells=2), "subcells = 2"), (dict(lists="push"), "lists = 'push'"),
                                           (dict(pairing="nearest"), "pairing = 'nearest'"),
                                           (dict(collide_every=5), "collide_every = 5"),
                                           (dict(acceptance="linear"), "acceptance = 'linear'")])
def test_the_pair_settings_are_refused_by_the_models_without_cell_pairs(collisions, setting, shown):
    with pytest.raises(ValueError, match=rf"stochastic\.{shown} with collisions = '{collisions}'"):
        ParticleCloudConfig(name="gas", count=N, diameter=D, density=1000.0, collisions=collisions,
                            stochastic=setting)
