"""LES–DPS: deterministic hard-sphere collisions of the cloud's own particles (paper Sect. 2.3–2.4).

Per particle sub-step: push every particle (:class:`~stocoll.particles.motion.Mover`),
then find and resolve every contact during the sub-step in time order with
chains (:func:`stocoll.collisions.dps.collide_substep`), and interpolate the
fluid velocity seen again at the particles that collisions moved.
"""

from __future__ import annotations

import time as _time

import numpy as np

from .dps import DISPLACEMENT_MARGIN, MIN_RESTITUTION, Workspace
from .model import COLLISION_MODELS, CollisionModel, CollisionRecords


@COLLISION_MODELS.register("dps")
class DeterministicCollisions(CollisionModel):
    """Hard spheres with restitution coefficient ``restitution`` (``e_c``, in [0, 1]); of a polydisperse cloud,
    each of its class's diameter and mass (contact at ``(d_1 + d_2) / 2``)."""

    participants = 2
    hard_spheres = True  # the cloud's own particles: overlaps are checked with the statistics
    # on MPI ranks each sub-step resolves the rank's particles with ghost copies of its neighbours' within a
    # halo, verified against their owners and widened until every ghost's outcome is its owner's
    runs_on_ranks = True

    def __init__(self, restitution: float = 1.0):
        if not 0.0 <= restitution <= 1.0:
            raise ValueError(f"restitution = {restitution!r}: must be in [0, 1]")
        self.restitution = float(restitution)
        self.workspace = Workspace()
        #: sub-steps redone on MPI ranks with a wider halo (a chain of collisions reached beyond it)
        self.halo_retries = 0
        #: the first halo on MPI ranks, in widths of the layer of ghosts the rank's particles can meet
        self.halo_layers = 2.0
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
        if ctx.domain is not None:
            return self._advance_on_ranks(cloud, ctx)
        records = []
        k = ctx.kernels
        interpolation = cloud.mover.codes[0]
        for _ in range(ctx.substeps):
            d, mass = _sizes(cloud)
            ws = self.workspace.ensure(cloud.count)
            x0 = ws.x0
            np.copyto(x0, cloud.x)  # no allocation per sub-step
            cloud.mover.advance(cloud, ctx, substeps=1)
            t0 = _time.perf_counter()
            rec = k.collide_substep(x0, cloud.x, cloud.v, d, ctx.length, ctx.dt, self.restitution,
                                    workspace=ws, mass=mass)
            if rec["candidates"]:  # contacts along the straight paths: collisions, or ghosts of them
                records.append(_records(rec, cloud.ids, cloud.uf, rec["collisions"], ctx.time, rec["candidates"],
                                        cloud.size_class if cloud.polydisperse else None, self.restitution, mass))
            if rec["collisions"]:
                moved = np.unique(np.concatenate([rec["p"], rec["q"]]))
                k.interpolate_subset(ctx.points, ctx.frame, cloud.x, moved, ctx.inv_dx, interpolation, cloud.uf)
            self.collision_seconds += _time.perf_counter() - t0
        return records

    def _advance_on_ranks(self, cloud, ctx) -> list[CollisionRecords]:
        """The sub-steps of :meth:`advance` on MPI ranks (``ctx.domain``): the same contacts as one rank.

        After each push, the particles within a halo of every other rank's block are sent there as ghosts
        (positions at both ends of the sub-step, velocity, fluid seen, id); each rank resolves its own and
        its ghosts' contacts with the serial engine, then every owner sends back its particles' outcomes and
        each rank compares them with what it computed for the ghosts its own particles can meet (the inner
        half of the halo). A chain of collisions reaches one of those from beyond the halo only when it is
        longer than the outer half is wide: then the sub-step is redone with a halo twice as wide, so the
        result is the serial one. A collision is recorded by the rank of
        the pair's lower id (each pair once over the ranks).
        """
        records = []
        k, domain, comm = ctx.kernels, ctx.domain, ctx.domain.comm
        interpolation = cloud.mover.codes[0]
        d = cloud.diameter  # the largest: the halo is wide enough for every pair
        poly = cloud.polydisperse
        for _ in range(ctx.substeps):
            x0 = cloud.x.copy()
            cloud.mover.advance(cloud, ctx, substeps=1)
            t0 = _time.perf_counter()
            x1, v = cloud.x, cloud.v  # the pushed state: the engine works on copies, so a retry starts from it
            n = cloud.count
            step = x1 - x0
            step -= ctx.length * np.round(step / ctx.length)  # across the periodic boundary: the short way
            reach = float(comm.allreduce_max(float(np.sqrt(np.max(np.sum(step**2, axis=0), initial=0.0)))))
            # ghosts that can touch this rank's particles (which may stand one cell outside its block), and a halo
            # twice as wide for the ghosts that can touch those
            inner = d + 2.0 * DISPLACEMENT_MARGIN * reach + ctx.length / ctx.grid_points
            width = self.halo_layers * inner
            while True:
                masks = domain.halo_ranks(x1, width)
                sent = {"x0": x0, "x1": x1, "v": v, "uf": cloud.uf, "ids": cloud.ids}
                if poly:
                    sent["size_class"] = cloud.size_class
                ghosts = domain.exchange(sent, masks)
                X0 = np.ascontiguousarray(np.concatenate([x0, ghosts["x0"]], axis=1))
                X1 = np.ascontiguousarray(np.concatenate([x1, ghosts["x1"]], axis=1))
                V = np.ascontiguousarray(np.concatenate([v, ghosts["v"]], axis=1))
                dd, mass = d, None
                if poly:
                    classes = np.concatenate([cloud.size_class, ghosts["size_class"]])
                    dd = np.asarray(cloud.sizes.diameters)[classes]
                    mass = cloud.sizes.relative_masses()[classes]
                rec = k.collide_substep(X0, X1, V, dd, ctx.length, ctx.dt, self.restitution, candidate_pairs=True,
                                        mass=mass)
                # every owner's outcome of its particles, in the order the ghosts arrived
                truth = domain.exchange({"x1": X1[:, :n], "v": V[:, :n]}, masks)
                check = domain.near(ghosts["x1"], domain.rank, inner)  # the ghosts this rank's particles can meet
                wrong = not (np.array_equal(truth["x1"][:, check], X1[:, n:][:, check])
                             and np.array_equal(truth["v"][:, check], V[:, n:][:, check]))
                if not comm.allreduce_max(int(wrong)):
                    break
                width *= 2.0
                self.halo_retries += 1
                if width > ctx.length:  # pragma: no cover - a chain through the whole box
                    raise RuntimeError(f"cloud {cloud.name!r}: the collision halo grew beyond the box")
            ids = np.concatenate([cloud.ids, ghosts["ids"]])
            classes = np.concatenate([cloud.size_class, ghosts["size_class"]]) if poly else None
            uf = np.concatenate([cloud.uf, ghosts["uf"]], axis=1)
            cloud.x[...] = X1[:, :n]
            cloud.v[...] = V[:, :n]
            keep = _recorded_here(rec["p"], rec["q"], ids, n)
            candidates = int(np.count_nonzero(_recorded_here(rec["candidate_p"], rec["candidate_q"], ids, n)))
            if candidates:
                mine = {key: (a[..., keep]) for key, a in rec.items() if key in ("p", "q", "v1", "v2", "k")}
                records.append(_records(mine, ids, uf, int(np.count_nonzero(keep)), ctx.time, candidates, classes,
                                        self.restitution, mass))
            if rec["collisions"]:
                moved = np.unique(np.concatenate([rec["p"], rec["q"]]))
                moved = moved[moved < n]
                k.interpolate_subset(ctx.points, ctx.frame, cloud.x, moved, ctx.inv_dx, interpolation, cloud.uf)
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


def _sizes(cloud) -> tuple:
    """The engine's ``diameter`` and ``mass`` arguments for a cloud: its diameter and ``None`` (equal masses) when
    monodisperse, else each particle's diameter and relative mass."""
    if not cloud.polydisperse:
        return cloud.diameter, None
    return cloud.diameters(), cloud.mass_ratio()


def _recorded_here(p: np.ndarray, q: np.ndarray, ids: np.ndarray, owned: int) -> np.ndarray:
    """Which pairs (local indices ``p``, ``q``; the first ``owned`` are this rank's particles) this rank records:
    its own pairs, and a pair with a ghost when its particle has the lower id (the ghost's rank records the
    others), so that every pair is counted once over the ranks."""
    mine_p, mine_q = p < owned, q < owned
    lower_p = ids[p] < ids[q]
    return (mine_p & mine_q) | (mine_p & ~mine_q & lower_p) | (~mine_p & mine_q & ~lower_p)


def _records(rec: dict, ids: np.ndarray, uf: np.ndarray, collisions: int, time: float,
             candidates: int, size_class: np.ndarray | None = None, restitution: float = 1.0,
             mass: np.ndarray | None = None) -> CollisionRecords:
    """The sub-step's records with partner 1 the particle of the lower id (the normal ``k`` from 1 to 2), so
    that the statistics that tell the partners apart (``R_pp``, each partner's slip) do not depend on the order
    in which the contact search met the pair, nor on the number of ranks."""
    p, q = rec["p"], rec["q"]
    swap = ids[p] > ids[q]
    first, second = np.where(swap, q, p), np.where(swap, p, q)
    v1 = np.where(swap, rec["v2"], rec["v1"])
    v2 = np.where(swap, rec["v1"], rec["v2"])
    k = np.where(swap, -rec["k"], rec["k"])
    classes = None if size_class is None else np.stack([size_class[first], size_class[second]])
    if mass is None:
        factors = np.full((2, 1), 0.5 * (1.0 + restitution))
    else:  # (1 + e_c) times the other's share of the pair's mass
        m1, m2 = mass[first], mass[second]
        factors = (1.0 + restitution) * np.stack([m2, m1]) / (m1 + m2)
    return CollisionRecords(v1, v2, k, uf[:, first], uf[:, second], collisions, time, ghosts=candidates,
                            classes=classes, factors=factors)
