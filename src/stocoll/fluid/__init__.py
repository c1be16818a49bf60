"""Fluid phase: pseudo-spectral LES of forced homogeneous isotropic turbulence."""

from .initial import INITIAL_CONDITIONS
from .forcing import FORCINGS, LinearForcing, NoForcing, TriggeredForcing
from .sgs import SGS_MODELS, NoSGS, Smagorinsky
from .solver import FluidSolver, SimulationDiverged
from .timestepping import RK3, RK4, SCHEMES, cfl_bound

__all__ = ["INITIAL_CONDITIONS", "FORCINGS", "LinearForcing", "NoForcing", "TriggeredForcing", "SGS_MODELS", "NoSGS",
           "Smagorinsky", "FluidSolver", "SimulationDiverged", "RK3", "RK4", "SCHEMES", "cfl_bound"]
