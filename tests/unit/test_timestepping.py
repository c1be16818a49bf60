import numpy as np
import pytest

from stocoll.fluid import SCHEMES
from stocoll.fluid.initial import random_isotropic


@pytest.mark.parametrize("name", list(SCHEMES))
def test_tableau_order_conditions(name):
    SCHEMES[name].check()


@pytest.mark.parametrize("name,order", [("RK3", 3), ("RK4", 4)])
def test_temporal_order_of_accuracy_on_turbulence(solver_factory, name, order):
    """Halving dt divides the error of the nonlinear viscous flow by 2^order."""
    T = 0.2
    errors = []
    ref = None
    for dt in (0.025, 0.0125, 0.00625, 0.0015625):
        s = solver_factory(n=16, viscosity=0.02, scheme=name, dt=dt)
        s.set_state(random_isotropic(s.grid, 1.0, 3.0, seed=3))
        for _ in range(int(round(T / dt))):
            s.step()
        if dt == 0.0015625:
            ref = s.c.copy()
        else:
            errors.append(s.c.copy())
    errs = [np.abs(e - ref).max() for e in errors]
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # observed order within 0.35 of the formal order (the reference has its own small error)
    assert np.all(np.abs(rates - order) < 0.35), rates
