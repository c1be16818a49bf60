"""Particle–particle collisions: the models (:data:`~stocoll.collisions.COLLISION_MODELS`) and their parts.

- ``none``: :class:`~stocoll.particles.cloud.FreeMotion`;
- ``dps``: :class:`DeterministicCollisions`, hard spheres resolved in time order (LES–DPS);
- ``sop``, ``csop``: :class:`SOP`, :class:`CSOP`, stochastic one-particle models with the frequency
  algorithms of :data:`FREQUENCY_ALGORITHMS` (LFA, GFA) and the ``R_pp`` models of :data:`RPP_MODELS`;
- ``neighbour``: :class:`NeighbourCollisions`, LFA collisions with a real neighbour as the partner;
- ``pairs``: :class:`PairCollisions`, random pairs of each grid cell colliding as real pairs;
- ``csop-acceleration``: :class:`AccelerationCSOP`, CSOP with the partner conditioned on the fluid velocity
  seen and its rate of change along the path (the LFA);
- ``csop-fluid-acceleration``: :class:`FluidAccelerationCSOP`, the same with the fluid's own acceleration
  ``Du/Dt`` at the particle in place of the rate along the path.

The same models on NumPy arrays from one's own code: :mod:`stocoll.collide`.
"""

from .correlation import RPP_MODELS
from .deterministic import DeterministicCollisions
from .frequency import FREQUENCY_ALGORITHMS, G0_MODELS, GlobalFrequency, LocalFrequency
from .hard_sphere import collide_pair, contact_time
from .model import COLLISION_MODELS, CollisionModel, CollisionRecords
from .partner import PARTNER_MODELS, CovarianceError
from .settings import StochasticConfig
from .stochastic import CSOP, SOP, StochasticCollisions
from .real import RealPartnerCollisions  # noqa: E402  (after the stochastic model it extends)
from .neighbour import NeighbourCollisions  # noqa: E402
from .pairs import PairCollisions  # noqa: E402
from .fluid_state import AccelerationCSOP, FluidAccelerationCSOP  # noqa: E402

__all__ = ["AccelerationCSOP", "COLLISION_MODELS", "CSOP", "CollisionModel", "CollisionRecords", "CovarianceError",
           "DeterministicCollisions", "FluidAccelerationCSOP", "FREQUENCY_ALGORITHMS", "G0_MODELS", "GlobalFrequency", "LocalFrequency",
           "NeighbourCollisions", "PARTNER_MODELS", "PairCollisions", "RealPartnerCollisions", "RPP_MODELS", "SOP", "StochasticCollisions", "StochasticConfig", "collide_pair",
           "contact_time"]
