"""The particle phase: a thin sequence of clouds sharing one flow.

One-way coupled clouds read the fluid velocity on the grid and never act on
it, so any number of them (the paper's four cases, tracers, one per
collision model) share one turbulent flow. A two-way coupled cloud's drag
acts back on the fluid: the force on the fluid per unit mass,

    f(x_g) / rho_f = - sum_p m_p J_p W(x_g - x_p) / (rho_f dV dt_f),

with ``J_p`` the particle's drag velocity change over the fluid step
(:func:`~stocoll.particles.kernels.add_impulse`), ``W`` the weights of its
interpolation (:func:`~stocoll.particles.kernels.spread`, the transpose of
the interpolation: they sum to one, so the fluid gains exactly the momentum
the particles lose), ``x_p`` the midpoint of its path over the step and
``dV = (L/N)^3``. With gravity, the mean pressure gradient that balances the
mixture's weight in the periodic box adds ``- sum_p m_p g' / (rho_f L^3)``
to the mean mode: the total momentum of fluid and particles is conserved.

Order of work in :meth:`ParticlePhase.advance` (called before the fluid
step, with the velocity at ``t_n`` frozen): for each cloud, its collision
model's ``substeps`` sub-steps of ``dt_f / substeps`` (push and collisions);
a two-way cloud's impulse spread onto the grid; migration to the owning
ranks; the collision model's ``after_step`` on the migrated particles (the
step's field still at hand); clouds are re-sorted by grid cell every ``sort_every`` steps. The
force of the two-way clouds over the step is :attr:`ParticlePhase.force`
(this rank's block, ghost layers summed into their owners), for the fluid
step that follows.
"""

from __future__ import annotations

import time as _time

import numpy as np

from .cloud import ParticleCloud, StepContext
from .domain import WholeDomain

#: names the phase's checkpoint uses beside the clouds' (a cloud may not take them)
RESERVED_NAMES = frozenset({"seconds", "contact_seconds", "last_sample_step"})
#: ``numerics.field_storage``: the precision of the field the interpolations read
FIELD_STORAGES = {"float64": np.float64, "float32": np.float32}


def check_cloud_names(names) -> None:
    """Refuse repeated cloud names and names the checkpoint reserves (``ValueError`` naming them)."""
    names = list(names)
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"particle cloud names must be unique: {', '.join(dup)} repeated")
    reserved = sorted(set(names) & RESERVED_NAMES)
    if reserved:
        raise ValueError(f"particle cloud name {reserved[0]!r} is reserved (checkpoint keys: "
                         f"{', '.join(sorted(RESERVED_NAMES))}); choose another")


class ParticlePhase:
    """Clouds advanced together on one frozen velocity field.

    Parameters
    ----------
    clouds : sequence of ParticleCloud
        With unique names.
    length : float
        Box side ``L`` [m].
    grid_points : int
        Grid points per side ``N``.
    dt : float
        Fluid time step [s].
    substeps : int
        Particle sub-steps per fluid step.
    sort_every : int
        Re-sort by grid cell every this many steps (0: never).
    kernels
        The kernel backend (:mod:`stocoll.kernels`).
    domain : WholeDomain or BlockDomain
        Which particles this rank owns (:mod:`stocoll.particles.domain`); on MPI ranks each cloud keeps
        its share of the particles it was built with, and particles migrate after every step.
    field_storage : {"float64", "float32"}
        Precision of the field the interpolations read (``numerics.field_storage``).
    """

    def __init__(self, clouds, *, length: float, grid_points: int, dt: float, substeps: int, sort_every: int,
                 kernels, domain=None, field_storage: str = "float64"):
        self.clouds: list[ParticleCloud] = list(clouds)
        check_cloud_names(c.name for c in self.clouds)
        for c in self.clouds:
            if not (np.all(np.isfinite(c.inv_tau_stokes)) and np.all(np.isfinite(c.re_coef))):
                raise ValueError(f"cloud {c.name!r} has no drag coefficients: call its set_fluid(fluid density "
                                 f"[kg/m^3], viscosity [Pa s]) before passing it to a simulation")
        self.length = length
        self.n = grid_points
        self.dt = dt
        self.substeps = substeps
        self.sort_every = sort_every
        self.kernels = kernels
        if field_storage not in FIELD_STORAGES:
            raise ValueError(f"field_storage = {field_storage!r}; allowed: {', '.join(map(repr, FIELD_STORAGES))}")
        self.field_dtype = FIELD_STORAGES[field_storage]
        self.domain = domain if domain is not None else WholeDomain()
        if self.domain.ranks > 1:
            for c in self.clouds:
                if not c.collisions.runs_on_ranks:
                    raise ValueError(
                        f"cloud {c.name!r}: collision model {c.collisions.name!r} does not run across MPI ranks "
                        f"(it does not declare runs_on_ranks = True); run this case on one rank")
                self.domain.keep_owned(c)
        #: wall seconds spent advancing each cloud (push and collisions), for the cost of each model
        self.seconds: dict[str, float] = {c.name: 0.0 for c in self.clouds}
        #: clouds whose collision time is unknown (resumed from a checkpoint that did not keep it)
        self.collision_time_unknown: set[str] = set()
        for cloud in self.clouds:
            cloud.collisions.bind(cloud, length, grid_points, dt, substeps, comm=self.domain.comm)
            cloud.sort_by_cell(grid_points, length, kernels)
        #: the two-way clouds' force on the fluid per unit mass [m/s^2] over the last step, (3, this rank's
        #: block), and the mean pressure gradient's share (3,); None without two-way clouds
        self.force = None
        self.mean_force = np.zeros(3)
        self._spread = None

    def __len__(self) -> int:
        return len(self.clouds)

    def __iter__(self):
        return iter(self.clouds)

    def __getitem__(self, name: str) -> ParticleCloud:
        for c in self.clouds:
            if c.name == name:
                return c
        raise KeyError(f"no cloud named {name!r}; clouds: {', '.join(c.name for c in self.clouds)}")

    def __repr__(self) -> str:
        return "ParticlePhase(\n" + "".join(f"  {c!r},\n" for c in self.clouds) + ")"

    @property
    def count(self) -> int:
        """Number of particles of all clouds (on MPI ranks, this rank's)."""
        return sum(c.count for c in self.clouds)

    @property
    def inv_dx(self) -> float:
        """``N / L`` [1/m], the inverse grid spacing."""
        return self.n / self.length

    def initialize(self, velocity: np.ndarray) -> None:
        """Fluid velocity seen at the initial positions; initial velocities; the collision models' start."""
        u, frame = self.domain.field(velocity)
        for cloud in self.clouds:
            cloud.initialize(u, self.inv_dx, self.kernels, frame, self.field_dtype)

    def set_flow(self, lagrangian_time: float, taylor_time: float) -> None:
        """The fluid's time scales [s] for the collision models that use them."""
        for cloud in self.clouds:
            if cloud.collisions.needs_flow_timescales:
                cloud.collisions.set_flow(lagrangian_time, taylor_time)

    def advance(self, velocity: np.ndarray, step: int) -> dict[str, list]:
        """Advance every cloud over one fluid step on the frozen ``velocity`` (3, N, N, N; on MPI ranks the
        rank's physical block), then migrate the particles that left the rank's block; the two-way clouds'
        force on the fluid over the step into :attr:`force` (see the module docstring).

        Returns each cloud's collision records of the step (name -> list of
        :class:`~stocoll.collisions.CollisionRecords`).
        """
        u, frame = self.domain.field(velocity)
        ctx = StepContext(u, self.inv_dx, self.length, self.dt / self.substeps, self.substeps, step,
                          step * self.dt, self.kernels, frame, self.domain if self.domain.ranks > 1 else None,
                          self.field_dtype)
        coupled = [c for c in self.clouds if c.two_way]
        if coupled:
            if self._spread is None or self._spread.shape != u.shape:
                self._spread = np.empty(u.shape)
            self._spread[...] = 0.0
        records = {}
        for cloud in self.clouds:
            t0 = _time.perf_counter()
            cloud.begin_step()
            start = cloud.x.copy() if cloud.two_way else None
            records[cloud.name] = cloud.advance(ctx)
            if cloud.two_way:
                if self.domain.ranks > 1:  # a particle beyond the ghost layer would spread outside the array
                    self.domain.check_reach(cloud)
                self._spread_impulse(cloud, start, ctx.frame)
            self.domain.migrate(cloud)
            cloud.collisions.after_step(cloud, ctx)
            if self.sort_every and (step + 1) % self.sort_every == 0:
                cloud.sort_by_cell(self.n, self.length, self.kernels)
            self.seconds[cloud.name] += _time.perf_counter() - t0
        if coupled:
            self._finish_force(coupled)
        return records

    def _spread_impulse(self, cloud, start: np.ndarray, frame: np.ndarray) -> None:
        """Add ``-m_p J_p / (rho_f dV dt_f)`` of every particle of ``cloud`` at the midpoint of its path from
        ``start`` (overwritten with the midpoints)."""
        self.kernels.midpoints(start, cloud.x, self.length)
        dv = (self.length / self.n) ** 3
        scale = -cloud.particle_mass / (cloud.fluid_density * dv * self.dt)
        ratio = cloud.mass_ratio()
        if ratio is not None:  # size classes: each particle's mass relative to the largest one's
            cloud.impulse *= ratio
        self.kernels.spread(start, cloud.impulse, scale, frame, self.inv_dx, cloud.mover.codes[0], self._spread)

    def _finish_force(self, coupled) -> None:
        """The spread force summed over the ranks' ghost layers into :attr:`force`, and the mean pressure
        gradient balancing the two-way clouds' weight (less buoyancy) into :attr:`mean_force`."""
        d = self.domain
        if d.ranks > 1:
            d.sum_ghost_layers(self._spread, d.below, d.above, fill=False)
            self.force = np.ascontiguousarray(d.interior(self._spread))
        else:
            self.force = self._spread
        weight = sum(c.total_mass * c.gravity for c in coupled)
        weight = np.asarray(d.comm.allreduce_sum(np.asarray(weight, dtype=np.float64)))
        rho_f = coupled[0].fluid_density
        self.mean_force = -weight / (rho_f * self.length**3)

    def collision_seconds(self) -> dict[str, float]:
        """Wall seconds in collisions per cloud, for the models that time them separately and are known."""
        return {c.name: float(c.collisions.collision_seconds) for c in self.clouds
                if c.collisions.collision_seconds is not None and c.name not in self.collision_time_unknown}

    def state(self) -> dict:
        """Checkpoint state: the wall seconds spent on each cloud, and each cloud's state by name."""
        return {"seconds": dict(self.seconds), **{c.name: c.state() for c in self.clouds}}

    def load_state(self, d: dict) -> None:
        """Restore the checkpoint state of :meth:`state`: every cloud's state and the seconds spent on it.

        The collision time of a cloud is marked unknown when the checkpoint (of an earlier version) did not keep it.
        """
        self.seconds.update({k: float(v) for k, v in d.get("seconds", {}).items()})
        saved = {k: float(v) for k, v in d.get("contact_seconds", {}).items()}  # checkpoints of earlier versions
        for cloud in self.clouds:
            c = d[cloud.name]
            cloud.load_state(c)
            model = cloud.collisions
            if model.collision_seconds is None:
                continue
            if cloud.name in saved:
                model.collision_seconds = saved[cloud.name]
            elif "collision_seconds" not in c.get("collision_model", {}) and self.seconds.get(cloud.name, 0.0) > 0:
                self.collision_time_unknown.add(cloud.name)
