"""What the stochastic models with real partners share (:mod:`.neighbour`, :mod:`.pairs`).

Their partners are particles of the cloud found through its cells, so the LFA with the local ``n_p`` is
their frequency algorithm, the cloud is of one diameter and its particles are not parcels; the settings
that would say otherwise are refused before any work. They draw no fictitious partner: the partner
model's inputs are written as SOP's, and unused.
"""

from __future__ import annotations

from .stochastic import StochasticCollisions

__all__ = ["RealPartnerCollisions"]


class RealPartnerCollisions(StochasticCollisions):
    """Base of the stochastic models whose partners are real particles of the cells (see the module
    docstring); a subclass names itself (``key``) and says where its partners are (``partners``)."""

    partner = "sop"
    key = ""
    partners = ""
    #: the settings the cells decide, with the one value allowed
    REQUIRED = (("frequency", "lfa"), ("number_density", "local"), ("estimates", "global"), ("weight", 1.0))

    @classmethod
    def check_config(cls, cloud_config) -> None:
        cls._check_foreign_settings(cloud_config)
        s = cloud_config.stochastic
        name = cloud_config.name
        for key, allowed in cls.REQUIRED:
            if getattr(s, key) != allowed:
                raise ValueError(f"cloud {name!r}: stochastic.{key} = {getattr(s, key)!r} with collisions = "
                                 f"{cls.key!r}: {cls.partners}; allowed: {allowed!r}")
        if getattr(cloud_config, "sizes", None) is not None:
            raise ValueError(f"cloud {name!r}: collisions = {cls.key!r} with size classes (sizes): the model is "
                             "of one diameter; allowed: a diameter, no sizes")

    def collide(self, cloud, step, substep, kernels):
        raise ValueError(f"cloud {self.stream!r}: collisions = {self.key!r} advances with its push only "
                         "(Simulation, or the cloud's advance); its sub-step collisions alone are not available")
