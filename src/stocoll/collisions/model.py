"""The collision-model interface, its registry and the records a model hands to the statistics.

A collision model owns the sub-steps of its cloud's fluid step (push and
collisions, fused or split as it needs) and declares, as class attributes,
what the layers above use:

- ``participants``: real particles per recorded collision (2 for pairs of
  the cloud, 1 for a real particle and a fictitious partner, 0 for none);
- ``stochastic``: whether the model draws fictitious partners;
- ``output_variables``: ``name -> (units, long name)`` of the values
  :meth:`CollisionModel.inputs` returns each step (written to the cloud's time
  series);
- ``needs_flow_timescales``: whether :meth:`CollisionModel.set_flow` must be
  fed the fluid's Lagrangian and Taylor times;
- ``hard_spheres``: whether the cloud's own particles must not overlap (checked
  with the statistics);
- ``collision_seconds``: wall seconds spent in collisions, where they are
  separable from the push (``None`` otherwise);
- ``runs_on_ranks``: whether the model gives the same results with its
  cloud's particles spread over MPI ranks (the ``comm`` of
  :meth:`~CollisionModel.bind`); a model that does not declare it runs on
  one rank only.

Its state for a checkpoint is :meth:`~CollisionModel.state` /
:meth:`~CollisionModel.load_state`; :meth:`~CollisionModel.bind` gives it the
cloud, the box, the grid and the time steps before the first step, and
:meth:`~CollisionModel.after_step` the cloud after each fluid step, its
particles on the ranks that own them and the step's field still at hand. Config
names resolve through :data:`COLLISION_MODELS` (``particles.collisions``); a
model is built from its cloud's config with ``from_config(cloud_config)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..particles.cloud import FreeMotion
from ..registry import Registry

COLLISION_MODELS = Registry("collision model", "particles.collisions")


@dataclass(frozen=True)
class CollisionRecords:
    """Collisions of one batch (a sub-step of DPS, a fluid step of a stochastic model), each (3, m).

    ``v1``, ``v2`` pre-collision velocities of the two partners [m/s], ``k`` the normal from 1 to 2,
    ``f1``, ``f2`` the fluid velocity each partner sees [m/s]; ``count`` collisions that happened
    (``>= m`` when some were not recorded); ``time`` [s] of the batch; ``ghosts``: for pairs of the cloud,
    the pairs that would have come into contact had no collision been resolved (ghost collisions,
    Voßkuhle et al. 2014); ``classes`` (2, m) int64 the size classes of partners 1 and 2 (``None``: one class);
    ``factors`` (2, 1) or (2, m) each partner's update factor ``F_1 = (1 + e_c) m_2 / (m_1 + m_2)`` (and
    ``F_2`` with ``m_1``): the collision changed ``v1`` by ``-F_1 (w.k) k`` and ``v2`` by ``+F_2 (w.k) k``,
    ``w = v1 - v2`` (``None``: 1, equal elastic spheres).
    """

    v1: np.ndarray
    v2: np.ndarray
    k: np.ndarray
    f1: np.ndarray
    f2: np.ndarray
    count: int
    time: float
    ghosts: int = 0
    classes: np.ndarray | None = None
    factors: np.ndarray | None = None


class CollisionModel(FreeMotion):
    """Base of collision models: by default the particles only move (see the module docstring)."""

    runs_on_ranks = False


COLLISION_MODELS.register("none", FreeMotion)
