"""LES–DPS: deterministic hard-sphere collisions of the cloud's own particles (paper Sect. 2.3–2.4).

Per particle sub-step: push every particle (:class:`~stocoll.particles.motion.Mover`),
then find and resolve every contact during the sub-step in time order with
chains (:func:`stocoll.collisions.dps.collide_substep`), and interpolate the
fluid velocity seen again at the particles that collisions moved.
"""

from __future__ import annotations

import time as _time

import numpy as np

from .dps import MIN_RESTITUTION, Workspace
from .model import COLLISION_MODELS, CollisionModel, CollisionRecords


@COLLISION_MODELS.register("dps")
class DeterministicCollisions(CollisionModel):
    """Hard spheres of equal size with restitution coefficient ``restitution`` (``e_c``, in [0, 1])."""

    participants = 2
    hard_spheres = True  # the cloud's own particles: overlaps are checked with the statistics

    def __init__(self, restitution: float = 1.0):
        if not 0.0 <= restitution <= 1.0:
            raise ValueError(f"restitution = {restitution!r}: must be in [0, 1]")
        self.restitution = float(restitution)
        self.workspace = Workspace()
        #: wall seconds in contact search, resolution and the fluid seen at moved particles
        self.collision_seconds = 0.0

    @classmethod
    def from_config(cls, cloud_config) -> "DeterministicCollisions":
        """The model of a cloud from its configuration section (its ``restitution``)."""
        return cls(cloud_config.restitution)

    @classmethod
    def check_config(cls, cloud_config) -> None:
        """Refuse a restitution below ``stocoll.collisions.dps.MIN_RESTITUTION`` (0.1: inelastic collapse)."""
        if cloud_config.restitution < MIN_RESTITUTION:
            raise ValueError(
                f"cloud {cloud_config.name!r}: restitution = {cloud_config.restitution:g} with deterministic "
                f"collisions: below {MIN_RESTITUTION:g} touching spheres undergo an inelastic collapse (an "
                f"endless chain of collisions; three in a row already below 0.072) that an event-driven engine "
                f"cannot resolve; allowed: restitution in [{MIN_RESTITUTION:g}, 1] for collisions = 'dps'")

    def describe(self) -> str:
        """One-line description: ``DPS hard spheres`` and the restitution coefficient ``e_c``."""
        return f"DPS hard spheres, e_c = {self.restitution:g}"

    def __repr__(self) -> str:
        return f"DeterministicCollisions(restitution={self.restitution:g})"

    def advance(self, cloud, ctx) -> list[CollisionRecords]:
        """``ctx.substeps`` sub-steps: push, then every contact of the sub-step; records one batch per sub-step
        with collisions, the fluid seen at the end of the push (before the collided move)."""
        records = []
        k = ctx.kernels
        interpolation = cloud.mover.codes[0]
        for _ in range(ctx.substeps):
            ws = self.workspace.ensure(cloud.count)
            x0 = ws.x0
            np.copyto(x0, cloud.x)  # no allocation per sub-step
            cloud.mover.advance(cloud, ctx, substeps=1)
            t0 = _time.perf_counter()
            rec = k.collide_substep(x0, cloud.x, cloud.v, cloud.diameter, ctx.length, ctx.dt, self.restitution,
                                    workspace=ws)
            if rec["candidates"]:  # contacts along the straight paths: collisions, or ghosts of them
                p, q = rec["p"], rec["q"]
                records.append(CollisionRecords(rec["v1"], rec["v2"], rec["k"], cloud.uf[:, p], cloud.uf[:, q],
                                                rec["collisions"], ctx.time, ghosts=rec["candidates"]))
            if rec["collisions"]:
                moved = np.unique(np.concatenate([p, q]))
                k.interpolate_subset(ctx.velocity, ctx.frame, cloud.x, moved, ctx.inv_dx, interpolation, cloud.uf)
            self.collision_seconds += _time.perf_counter() - t0
        return records

    def attributes(self) -> dict:
        return {"restitution": self.restitution}

    def state(self) -> dict:
        """Checkpoint state: ``collision_seconds``, the wall seconds spent in collisions so far."""
        return {"collision_seconds": self.collision_seconds}

    def load_state(self, d: dict) -> None:
        """Restore the state of :meth:`state` (``collision_seconds``, kept when absent)."""
        self.collision_seconds = float(d.get("collision_seconds", self.collision_seconds))
