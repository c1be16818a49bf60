import numpy as np
import pytest

from stocoll.fluid.initial import taylor_green_2d
from stocoll.statistics import EulerianAutocorrelation, FluidStatistics, energy_spectrum


def test_spectrum_integrates_to_energy(turbulent_solver):
    s = turbulent_solver
    e = energy_spectrum(s)
    assert np.sum(e) * s.grid.box.kappa0 == pytest.approx(s.kinetic_energy(), rel=1e-12)


def test_single_mode_statistics(solver_factory):
    """2-D Taylor-Green mode: q = V0^2/4, eps = 2 nu k^2 q, all energy in the shell |k| = sqrt(2) k0."""
    nu = 0.01
    s = solver_factory(n=16, viscosity=nu)
    s.set_state(taylor_green_2d(s.grid, 2.0, s.backend))
    st = FluidStatistics().compute(s)
    assert st["q_f2"] == pytest.approx(1.0, rel=1e-12)
    assert st["eps_res"] == pytest.approx(2 * nu * 2 * 1.0, rel=1e-12)
    e = energy_spectrum(s)
    assert np.argmax(e) == 1 and e[1] * s.grid.box.kappa0 == pytest.approx(1.0)
    # L_11 = pi/(2 u'^2) E/kappa * dkappa with kappa = kappa0 (the shell it falls in)
    urms2 = 2 / 3
    assert st["integral_length"] == pytest.approx(np.pi / (2 * urms2) * 1.0 / 1.0, rel=1e-12)
    assert st["max_divergence"] < 1e-12


def test_isotropic_relations(turbulent_solver):
    st = FluidStatistics().compute(turbulent_solver)
    nu = turbulent_solver.viscosity
    assert st["taylor_microscale"] == pytest.approx(np.sqrt(15 * nu * st["u_rms"] ** 2 / st["eps_res"]))
    assert st["eta"] == pytest.approx((nu**3 / st["eps"]) ** 0.25)
    assert st["eps"] == pytest.approx(st["eps_res"] + st["eps_sgs"])
    assert st["eps_sgs"] > 0


def test_autocorrelation_of_an_ou_signal_gives_its_integral_time():
    """A field whose points follow independent OU processes with time T has R(tau) = exp(-tau/T), T_E = T."""
    n, dt, T = 8, 0.01, 0.2
    ac = EulerianAutocorrelation(n, n**3, 1, lags=200, dt=dt)
    rng = np.random.default_rng(0)
    a = np.exp(-dt / T)
    u = rng.standard_normal((3, n, n, n))
    for _ in range(4000):
        u = a * u + np.sqrt(1 - a * a) * rng.standard_normal(u.shape)
        ac.sample(u)
    tau, r = ac.correlation()
    assert r[0] == 1.0
    np.testing.assert_allclose(r[:40], np.exp(-tau[:40] / T), atol=0.03)
    # integral to the first zero crossing of a noisy exponential: within ~5 %
    assert ac.integral_time() == pytest.approx(T, rel=0.08)


def test_autocorrelation_state_round_trip():
    ac = EulerianAutocorrelation(8, 64, 2, lags=5, dt=0.1)
    rng = np.random.default_rng(1)
    for _ in range(7):
        ac.sample(rng.standard_normal((3, 8, 8, 8)))
    st = ac.state()
    b = EulerianAutocorrelation(8, 64, 2, lags=5, dt=0.1)
    b.load_state(st)
    u = rng.standard_normal((3, 8, 8, 8))
    ac.sample(u)
    b.sample(u)
    assert ac.integral_time() == b.integral_time()
