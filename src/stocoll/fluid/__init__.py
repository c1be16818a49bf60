"""Fluid phase: pseudo-spectral LES of forced homogeneous isotropic turbulence."""

from .initial import INITIAL_CONDITIONS
from .forcing import FORCINGS, Forcing, LinearForcing, NoForcing, TriggeredForcing
from .sgs import SGS_MODELS, NoSGS, Smagorinsky
from .solver import FluidSolver, SimulationDiverged
from .timestepping import RK3, RK4, SCHEMES, ButcherTableau, cfl_bound

__all__ = ["INITIAL_CONDITIONS", "FORCINGS", "Forcing", "LinearForcing", "NoForcing", "TriggeredForcing", "SGS_MODELS", "NoSGS",
           "Smagorinsky", "FluidSolver", "SimulationDiverged", "RK3", "RK4", "SCHEMES", "ButcherTableau", "cfl_bound"]
