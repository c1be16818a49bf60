"""Statistics of the flow, the particle clouds and their collisions, with the paper's theory; per-cloud recorders."""

from .fluid import EulerianAutocorrelation, FluidStatistics, RunningAutocorrelation, energy_spectrum

__all__ = ["EulerianAutocorrelation", "FluidStatistics", "RunningAutocorrelation", "energy_spectrum"]
