"""Statistics of the flow, the particle clouds and their collisions, with the paper's theory; per-cloud recorders."""

from .fluid import EulerianAutocorrelation, FluidStatistics, energy_spectrum

__all__ = ["EulerianAutocorrelation", "FluidStatistics", "energy_spectrum"]
