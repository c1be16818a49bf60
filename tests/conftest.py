import numpy as np
import pytest

from stocoll.backend import make_backend
from stocoll.fluid import FluidSolver, NoForcing, NoSGS, Smagorinsky
from stocoll.fluid.initial import random_isotropic
from stocoll.grid import PeriodicBox, SpectralGrid


def make_solver(n=16, length=2 * np.pi, viscosity=0.01, sgs=None, forcing=None, scheme="RK3", dt=0.01,
                threads=1):
    grid = SpectralGrid(PeriodicBox(length, n))
    backend = make_backend(grid, threads=threads, planner="estimate")
    return FluidSolver(grid, backend, viscosity, sgs or NoSGS(), forcing or NoForcing(), scheme, dt)


@pytest.fixture
def solver_factory():
    return make_solver


@pytest.fixture
def turbulent_solver():
    """A 16^3 LES-like random field (energy 0.5, peak k = 3) in a 2 pi box."""
    s = make_solver(n=16, sgs=Smagorinsky(0.17, 2 * np.pi / 16))
    s.set_state(random_isotropic(s.grid, 0.5, 3.0, seed=7))
    return s
