"""Exact properties of the discrete Navier-Stokes solver, to round-off."""

import numpy as np
import pytest

from stocoll.fluid import Smagorinsky
from stocoll.fluid.initial import random_isotropic, taylor_green_2d
from stocoll.validation import taylor_green_2d_exact


@pytest.mark.parametrize("scheme", ["RK3", "RK4"])
@pytest.mark.parametrize("mode", [1, 3])
def test_decaying_taylor_green_2d_to_round_off(solver_factory, scheme, mode):
    """The 2-D Taylor-Green mode is an exact solution; the integrating factor makes its decay exact."""
    nu, dt = 0.05, 0.1  # nu k^2 dt up to 0.45: far beyond what an explicit viscous step could take
    s = solver_factory(n=16, viscosity=nu, scheme=scheme, dt=dt)
    s.set_state(taylor_green_2d(s.grid, 1.0, s.backend, mode=mode))
    c0 = s.c.copy()
    for _ in range(50):
        s.step()
    exact = taylor_green_2d_exact(c0, nu, mode * s.grid.box.kappa0, s.time)
    assert np.abs(exact).max() > 1e-3  # the mode has decayed but is still there
    assert np.abs(s.c - exact).max() < 1e-14


def test_divergence_stays_at_round_off(turbulent_solver):
    s = turbulent_solver
    urms_k = np.sqrt(2 * s.kinetic_energy()) * s.grid.kmax_dealiased
    for _ in range(20):
        s.step()
    assert s.max_divergence() < 1e-13 * urms_k


def test_nonlinear_term_conserves_energy(solver_factory):
    """sum u . N(u) is round-off without viscosity or sub-grid model (exact 2/3 dealiasing)."""
    s = solver_factory(n=24, viscosity=0.0)
    s.set_state(random_isotropic(s.grid, 1.0, 4.0, seed=11))
    n = s.nonlinear_term(s.c)
    scale = np.sqrt(s.dot(s.c, s.c) * s.dot(n, n))
    assert scale > 1.0  # the term is far from zero ...
    assert abs(s.dot(s.c, n)) < 1e-14 * scale  # ... but does no work


def test_smagorinsky_term_dissipates_exactly_eps_sgs(solver_factory):
    """With the sub-grid model, <u . N(u)> = -<2 nu_sgs S:S> to round-off: the stress has the dissipative sign.

    Exact in discrete form too: u is band-limited, so the sum over retained modes equals the grid sum
    <grad u : T> (discrete Parseval), whatever aliasing the product nu_sgs S carries.
    """
    n = 24
    s = solver_factory(n=n, viscosity=0.0, sgs=Smagorinsky(0.17, 2 * np.pi / n))
    s.set_state(random_isotropic(s.grid, 1.0, 4.0, seed=12))
    work = s.dot(s.c, s.nonlinear_term(s.c))
    eps_sgs = s.subgrid_dissipation()
    assert eps_sgs > 0.1
    assert work == pytest.approx(-eps_sgs, rel=1e-12)


def test_inviscid_energy_conserved_to_time_stepping_error(solver_factory):
    s = solver_factory(n=16, viscosity=0.0, scheme="RK4", dt=0.002)
    s.set_state(random_isotropic(s.grid, 0.5, 3.0, seed=5))
    q0 = s.kinetic_energy()
    for _ in range(100):
        s.step()
    assert abs(s.kinetic_energy() / q0 - 1) < 1e-8
