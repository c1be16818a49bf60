"""Particle-particle collisions (issue 4, in progress: the binary hard-sphere update and contact times)."""

from .hard_sphere import collide_pair, contact_time

__all__ = ["collide_pair", "contact_time"]
