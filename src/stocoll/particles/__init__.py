"""Lagrangian point particles: state, drag laws, interpolation, integrators (issue 3, in progress)."""

from .cloud import (
           DRAG_LAWS,
           INTEGRATORS,
           INTERPOLATIONS,
           ParticleCloud,
           make_cloud,
           particle_count,
           random_positions,
)

__all__ = ["DRAG_LAWS", "INTEGRATORS", "INTERPOLATIONS", "ParticleCloud", "make_cloud", "particle_count",
           "random_positions"]
