import numpy as np
import pytest

from stocoll.fluid import LinearForcing, TriggeredForcing
from stocoll.fluid.initial import random_isotropic


def triggered(**kw):
    p = dict(target_energy=0.135, kappa_min=170.0, kappa_max=550.0, correlation_time=0.026, amplitude=2.0, seed=4)
    p.update(kw)
    return TriggeredForcing(**p)


@pytest.fixture
def les(solver_factory):
    f = triggered()
    s = solver_factory(n=32, length=0.128, viscosity=1.47e-5, forcing=f, dt=6.75e-4)
    s.set_state(random_isotropic(s.grid, 0.1, 250.0, seed=1))
    return s, f


def scatter(s, f):
    v = np.zeros((3,) + s.grid.spectral_shape, dtype=complex)
    v.reshape(3, -1)[:, f.flat] = f.v
    return v


def test_triggered_field_is_solenoidal_real_in_band_with_set_energy(les):
    s, f = les
    f.begin_step(s, s.c, s.dt)
    v = scatter(s, f)
    k = s.grid.kmag
    assert np.all(v[:, (k < 170.0) | (k > 550.0)] == 0)
    kx, ky, kz = s.grid.wavevector
    div = kx[:, None, None] * v[0] + ky[None, :, None] * v[1] + kz[None, None, :] * v[2]
    assert np.abs(div).max() < 1e-12 * np.abs(v).max() * k.max()
    assert 0.5 * np.sum(s.grid.weight * np.abs(v) ** 2) == pytest.approx(4.0 * 0.135, rel=1e-12)
    w = v.copy()
    s.grid.enforce_hermitian(w)
    np.testing.assert_allclose(w, v, atol=1e-15)  # already Hermitian: a real field


def test_triggered_field_has_the_ou_time_correlation(les):
    """Correlation of v_trig over a lag tau is exp(-tau / T_trig) within its sampling error."""
    s, f = les
    f.begin_step(s, s.c, s.dt)
    z0 = f.z.copy()
    lag = 20
    for _ in range(lag):
        f.begin_step(s, s.c, s.dt)
    r = np.sum((np.conj(z0) * f.z).real) / np.sqrt(np.sum(np.abs(z0) ** 2) * np.sum(np.abs(f.z) ** 2))
    expected = np.exp(-lag * s.dt / 0.026)
    # ~2*3*M independent real Gaussian pairs: the estimator's std is about (1 - r^2) / sqrt(6 M)
    sigma = (1 - expected**2) / np.sqrt(6 * f.modes)
    assert abs(r - expected) < 5 * sigma


def test_controller_sign_follows_eq4(les):
    s, f = les
    f.begin_step(s, s.c, s.dt)  # q = 0.1 < 0.135: pushes along v_trig
    assert f.gain == pytest.approx((np.sqrt(0.135) - np.sqrt(0.1)) / (np.sqrt(0.135) * s.dt), rel=1e-12)
    s.c *= np.sqrt(0.2 / 0.1)
    f.begin_step(s, s.c, s.dt)  # q = 0.2 > 0.135: opposite sign
    assert f.gain < 0


def test_triggered_forcing_drives_energy_to_target(les):
    s, f = les
    for _ in range(150):
        s.step()
    assert s.kinetic_energy() == pytest.approx(0.135, rel=0.05)


def test_empty_band_is_a_clear_error(solver_factory):
    with pytest.raises(ValueError, match="holds no resolved mode"):
        solver_factory(n=16, length=0.128, forcing=triggered(kappa_min=2000.0, kappa_max=3000.0))


def test_forcing_state_round_trip(les):
    s, f = les
    f.begin_step(s, s.c, s.dt)
    st = f.state()
    f.begin_step(s, s.c, s.dt)
    after = f.v.copy()
    f.load_state(st)
    f.begin_step(s, s.c, s.dt)
    np.testing.assert_array_equal(f.v, after)


def test_linear_forcing_holds_energy(solver_factory):
    f = LinearForcing(target_energy=0.5, relaxation_time=0.05)
    s = solver_factory(n=16, viscosity=0.02, forcing=f, dt=0.01)
    s.set_state(random_isotropic(s.grid, 0.3, 3.0, seed=2))
    for _ in range(200):
        s.step()
    # dq/dt = (q_t - q)/T holds exactly in continuous time: after 40 T only time-stepping error remains
    assert s.kinetic_energy() == pytest.approx(0.5, rel=1e-4)
    assert f.coefficient > 0


def test_constant_power_forcing_injects_exactly_its_power(solver_factory):
    """<f . u> = P at any state, only band modes forced; unforced, the energy rate is the dissipation alone."""
    from stocoll.fluid.forcing import ConstantPowerForcing

    f = ConstantPowerForcing(2.25, 170.0, 550.0)
    s = solver_factory(n=32, length=0.128, viscosity=1.47e-5, forcing=f, dt=6.75e-4)
    s.set_state(random_isotropic(s.grid, 0.1, 250.0, seed=1))
    rate = np.zeros_like(s.c)
    f.add(s, s.c, rate)
    assert s.dot(s.c, rate) == pytest.approx(2.25, rel=1e-12)
    k = s.grid.kmag
    assert np.all(rate[:, (k < 170.0) | (k > 550.0)] == 0)
    assert f.injection == 2.25
