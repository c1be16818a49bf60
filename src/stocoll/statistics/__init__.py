"""Statistics of the flow (and, later, of particles and collisions), with the paper's theory."""

from .fluid import EulerianAutocorrelation, FluidStatistics, energy_spectrum

__all__ = ["EulerianAutocorrelation", "FluidStatistics", "energy_spectrum"]
