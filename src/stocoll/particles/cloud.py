"""A cloud of inertial point particles: one object with its state, its mover and its collision model.

State as a structure of arrays (:data:`BYTES_PER_PARTICLE`): position,
velocity and fluid velocity seen (9 float64), id (int64) and the two
per-particle coefficients of the kernels (2 float64), plus 8 bytes per
particle transiently when re-sorting. Motion follows the paper's Eqs. 6–10
(:class:`~stocoll.particles.motion.Mover`); collisions are the cloud's
collision model (:mod:`stocoll.collisions`; :class:`FreeMotion` without).
A recorder (statistics and output, a layer above the physics) may be
attached as ``recorder``; the physics never reads it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..rng import philox
from . import kernels as numba_kernels
from .motion import Mover, stokes_time, volume_fraction
from .sizes import SizeDistribution, shuffled_classes

#: bytes of state per particle: x, v, u_f (9 float64), id (int64), 1/tau_St and Re_p / |w| (2 float64)
BYTES_PER_PARTICLE = 9 * 8 + 8 + 2 * 8
#: how a cloud and the fluid act on each other: the fluid on the particles only, or both ways
COUPLINGS = ("one-way", "two-way")


@dataclass(frozen=True)
class StepContext:
    """What a cloud needs to advance over one fluid step.

    ``velocity`` (3, N, N, N) the frozen fluid velocity at ``t_n`` [m/s] (on MPI ranks, the rank's
    block with its ghost layer), and :attr:`points` the same as the kernels read it; ``frame`` the grid
    points it holds, ``(N, origin_0, origin_1, origin_2)``
    (``stocoll.particles.kernels.trilinear``; ``None``: the whole field); ``inv_dx = N / L`` [1/m];
    ``length`` ``L`` [m]; ``dt`` the particle sub-step [s] and ``substeps`` their number; ``step`` the
    fluid step index ``n`` and ``time`` ``t_n`` [s]; ``kernels`` the kernel backend (:mod:`stocoll.kernels`);
    ``domain`` the particles' domain (:class:`~stocoll.particles.domain.BlockDomain` on MPI ranks; ``None``:
    one rank).
    """

    velocity: np.ndarray
    inv_dx: float
    length: float
    dt: float
    substeps: int
    step: int
    time: float
    kernels: Any
    frame: np.ndarray | None = None
    domain: Any = None
    field_dtype: Any = np.float64

    def __post_init__(self):
        if self.frame is None:
            object.__setattr__(self, "frame", numba_kernels.whole_frame(self.velocity.shape[1]))

    @cached_property
    def points(self) -> np.ndarray:
        """``velocity`` point-major, (N, N, N, 4) of ``field_dtype`` (the kernel backend's ``point_major``):
        the field the interpolations read; made once per step, on first use."""
        return self.kernels.point_major(self.velocity, dtype=self.field_dtype)

    @property
    def grid_points(self) -> int:
        """Grid points per side ``N`` of the whole field (the first word of ``frame``)."""
        return int(self.frame[0])


class FreeMotion:
    """No collisions: the particles only move (``collisions = 'none'``).

    The interface of every collision model (:class:`stocoll.collisions.CollisionModel`
    derives from it; its module docstring says what each member is for).
    """

    name = "none"
    participants = 0
    stochastic = False
    needs_flow_timescales = False
    hard_spheres = False
    output_variables: dict[str, tuple[str, str]] = {}
    collision_seconds = None
    runs_on_ranks = True

    @classmethod
    def from_config(cls, cloud_config) -> "FreeMotion":
        """The model of a cloud from its configuration section (nothing to read)."""
        return cls()

    def bind(self, cloud, length: float, grid_points: int, dt: float, substeps: int, comm=None) -> None:
        """Meet the cloud before its first step: box side [m], grid points per side, fluid step [s], sub-steps,
        and the ranks its particles are spread over (``comm``: :class:`~stocoll.parallel.MPIComm`; ``None``
        or :class:`~stocoll.parallel.SerialComm`: one rank holds them all)."""

    def initialize(self, cloud, kernels) -> None:
        """Start from the cloud's initial state (after :meth:`bind`)."""

    def advance(self, cloud, ctx: StepContext) -> list:
        """One fluid step of the cloud: its mover's ``ctx.substeps`` sub-steps of ``ctx.dt`` [s] on the frozen
        ``ctx.velocity``; no collisions, so no records (an empty list).
        """
        cloud.mover.advance(cloud, ctx)
        return []

    def after_step(self, cloud, ctx: StepContext) -> None:
        """After the fluid step of :meth:`advance`, once the cloud's particles are on the ranks that own them
        (``ctx`` still the step's): for a model that keeps values of the step's field at its particles; nothing
        here."""

    def set_flow(self, lagrangian_time: float, taylor_time: float) -> None:
        """The fluid's Lagrangian and Taylor times [s], for the models that need them: unused here."""

    def inputs(self) -> dict[str, float]:
        """Values of ``output_variables`` after the last step."""
        return {}

    def attributes(self) -> dict:
        """The model's settings as output-file attributes."""
        return {}

    def state(self) -> dict:
        """Checkpoint state: a dict of arrays and numbers (empty here)."""
        return {}

    def load_state(self, d: dict) -> None:
        """Restore the checkpoint state of :meth:`state` (nothing here)."""

    def describe(self) -> str:
        """One-line human-readable description of the model (``no collisions`` here)."""
        return "no collisions"

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


@dataclass(eq=False)
class ParticleCloud:
    """One cloud of particles, monodisperse or in size classes: state, mover and collision model.

    Attributes
    ----------
    x, v, uf : (3, n) float64
        Position in [0, L)^3 [m], velocity [m/s], fluid velocity seen (interpolated,
        undisturbed) [m/s].
    ids : (n,) int64
        Identity, kept through re-sorting (for random streams and tracking).
    diameter, density : float
        ``d_p`` [m] (of a polydisperse cloud: its largest class's), ``rho_p`` [kg/m^3].
    sizes : SizeDistribution or None
        The size classes of a polydisperse cloud (:mod:`stocoll.particles.sizes`); ``None``: every particle
        has ``diameter``.
    size_class : (n,) int64
        Each particle's size class (all 0 when monodisperse).
    initial_velocity : str
        ``'fluid'`` (the fluid velocity seen) or ``'zero'``, set by :meth:`initialize`.
    mover : Mover
        Drag law, interpolation and integrator.
    collisions
        The collision model (:data:`stocoll.collisions.COLLISION_MODELS`), :class:`FreeMotion` without.
    inv_tau_stokes, re_coef : (n,) float64
        Kernel coefficients ``1/tau_St`` [1/s] and ``rho_f d_p / mu_f`` [s/m] (:meth:`set_fluid`).
    """

    x: np.ndarray
    v: np.ndarray
    uf: np.ndarray
    ids: np.ndarray
    diameter: float
    density: float
    name: str = "particles"
    initial_velocity: str = "fluid"
    mover: Mover = field(default_factory=Mover)
    collisions: Any = field(default_factory=FreeMotion)
    recorder: Any = field(default=None, repr=False)
    coupling: str = "one-way"
    sizes: SizeDistribution | None = None
    size_class: np.ndarray | None = field(default=None, repr=False)
    inv_tau_stokes: np.ndarray = field(init=False, repr=False)
    re_coef: np.ndarray = field(init=False, repr=False)
    gravity: np.ndarray = field(init=False, repr=False)
    impulse: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        n = self.ids.size
        for a, nm in ((self.x, "x"), (self.v, "v"), (self.uf, "uf")):
            if a.shape != (3, n):
                raise ValueError(f"particle array {nm} has shape {a.shape}, expected (3, {n})")
        if self.size_class is None:
            self.size_class = np.zeros(n, dtype=np.int64)
        if self.size_class.shape != (n,):
            raise ValueError(f"size_class has shape {self.size_class.shape}, expected ({n},)")
        if self.sizes is not None and self.sizes.polydisperse and self.diameter != self.sizes.largest:
            raise ValueError(f"diameter = {self.diameter:g} m of a polydisperse cloud must be its largest class's, "
                             f"{self.sizes.largest:g} m")
        if self.coupling not in COUPLINGS:
            raise ValueError(f"coupling = {self.coupling!r}: must be one of {COUPLINGS}")
        self.inv_tau_stokes = np.full(n, np.nan)  # set by set_fluid
        self.re_coef = np.full(n, np.nan)
        self.fluid_density = math.nan  # set by set_fluid
        self.gravity = np.zeros(3)  # g' = g (1 - rho_f / rho_p), set by set_body_force
        self.impulse = np.zeros((3, 0))
        self.model_arrays: list[str] = []  # names of the collision model's per-particle arrays

    def __repr__(self) -> str:
        return (f"ParticleCloud({self.name!r}: {self.count} x {self.size_distribution.describe()}, rho_p = "
                f"{self.density:g} "
                f"kg/m^3; {self.mover.describe()}; {self.collisions.describe()})")

    @property
    def count(self) -> int:
        """Number of particles ``n`` (on MPI ranks, this rank's)."""
        return int(self.ids.size)

    @property
    def polydisperse(self) -> bool:
        """Whether the cloud has more than one size class."""
        return self.sizes is not None and self.sizes.polydisperse

    @property
    def size_distribution(self) -> SizeDistribution:
        """The cloud's size classes (one class of ``diameter`` when monodisperse)."""
        return self.sizes if self.polydisperse else SizeDistribution.monodisperse(self.diameter)

    @property
    def classes(self) -> int:
        """Number of size classes ``K`` (1 when monodisperse)."""
        return self.size_distribution.classes

    def diameters(self) -> np.ndarray:
        """Each particle's diameter (n,) [m]."""
        return np.asarray(self.size_distribution.diameters)[self.size_class]

    def mass_ratio(self) -> np.ndarray | None:
        """Each particle's mass relative to :attr:`particle_mass` (n,), ``(d / d_max)^3``; ``None`` when
        monodisperse (all one)."""
        return self.sizes.relative_masses()[self.size_class] if self.polydisperse else None

    def volume_fraction(self, box_length: float) -> float:
        """Volume fraction ``alpha_p`` of the cloud's spheres in the cube of side ``box_length`` [m]."""
        if self.polydisperse:
            return float(np.sum(np.pi * self.diameters() ** 3 / 6.0)) / box_length**3
        return volume_fraction(self.count, box_length, self.diameter)

    def set_fluid(self, density: float, viscosity: float) -> None:
        """Per-particle kernel coefficients from the fluid density [kg/m^3] and viscosity [Pa s]: those of each
        particle's diameter."""
        d = self.diameters() if self.polydisperse else self.diameter
        self.inv_tau_stokes[:], self.re_coef[:] = self.mover.coefficients(self.count, self.density, d, density,
                                                                           viscosity)
        self.fluid_density = float(density)

    def set_body_force(self, gravity, fluid_density: float) -> None:
        """The particles' body acceleration ``g' = g (1 - rho_f / rho_p)`` [m/s^2] from gravity ``g`` (3,)
        [m/s^2]: weight less buoyancy. Tracers follow the fluid: none."""
        g = np.asarray(gravity, dtype=np.float64).reshape(3)
        self.gravity = np.zeros(3) if self.mover.tracer else g * (1.0 - fluid_density / self.density)

    @property
    def two_way(self) -> bool:
        """Whether the cloud's drag acts on the fluid (``coupling = 'two-way'``)."""
        return self.coupling == "two-way"

    @property
    def particle_mass(self) -> float:
        """The mass [kg] one computational particle stands for, ``rho_p pi d^3 / 6`` times the collision
        model's parcel weight (1 unless the model has one); of a polydisperse cloud, the largest class's
        (the others' relative to it in :meth:`mass_ratio`)."""
        weight = float(getattr(getattr(self.collisions, "settings", None), "weight", 1.0))
        return self.density * math.pi * self.diameter**3 / 6.0 * weight

    def begin_step(self) -> None:
        """Before a fluid step: a two-way cloud's drag impulse starts from zero (one slot per particle)."""
        self.impulse = np.zeros((3, self.count if self.two_way else 0))

    @property
    def total_mass(self) -> float:
        """The mass [kg] of this rank's particles (computational particles times their parcel weight)."""
        ratio = self.mass_ratio()
        return self.particle_mass * (self.count if ratio is None else float(np.sum(ratio)))

    def stokes_time(self, viscosity: float) -> float:
        """``tau_St`` for ``f_D = 1`` [s] (0 for tracers); of a polydisperse cloud, the largest class's."""
        return 0.0 if self.mover.tracer else stokes_time(self.density, self.diameter, viscosity)

    def initialize(self, velocity: np.ndarray, inv_dx: float, kernels=numba_kernels, frame=None,
                   field_dtype=np.float64) -> None:
        """Fluid velocity seen at the positions; velocity the fluid's (``initial_velocity = 'fluid'``, always
        for tracers) or ``'zero'``; the collision model's start (its on-line estimates). ``frame``: the grid
        points ``velocity`` holds (default: the whole field); ``field_dtype`` the precision it is read in
        (:attr:`StepContext.points`)."""
        frame = numba_kernels.whole_frame(velocity.shape[1]) if frame is None else frame
        kernels.interpolate(kernels.point_major(velocity, dtype=field_dtype), frame, self.x, inv_dx,
                            self.mover.codes[0], self.uf)
        self.v[...] = self.uf if (self.initial_velocity == "fluid" or self.mover.tracer) else 0.0
        self.collisions.initialize(self, kernels)

    def advance(self, ctx: StepContext) -> list:
        """One fluid step: the collision model's sub-steps (push and collisions). Returns its collision
        records (:class:`stocoll.collisions.CollisionRecords`, in time order)."""
        records = self.collisions.advance(self, ctx)
        self.mover.end_step(self)
        return records

    def sort_by_cell(self, grid_points: int, box_length: float, kernels=numba_kernels) -> None:
        """Reorder all arrays by grid cell (O(n), stable): interpolation then reads from cache."""
        order = kernels.cell_order(self.x, grid_points / box_length, grid_points)
        for name in self.particle_arrays:
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[..., order]))

    #: the per-particle arrays every cloud has, moved together by :meth:`take` and :meth:`extend`
    PARTICLE_ARRAYS = ("x", "v", "uf", "ids", "inv_tau_stokes", "re_coef", "size_class")

    @property
    def particle_arrays(self) -> tuple[str, ...]:
        """The names of every per-particle array, last axis the particles, :data:`PARTICLE_ARRAYS` and those a
        collision model added (:meth:`add_particle_array`), sorted, migrated and checkpointed together."""
        return self.PARTICLE_ARRAYS + tuple(self.model_arrays)

    def add_particle_array(self, name: str, values: np.ndarray) -> None:
        """Carry a collision model's per-particle state ``values`` (..., n) as attribute ``name``, moved with
        the particles from now on (a name the cloud has already is refused, unless it is a model array of the
        same shape, which is then left as it is)."""
        if name in self.model_arrays:
            if getattr(self, name).shape[-1] != self.count:
                raise ValueError(f"particle array {name!r} has {getattr(self, name).shape[-1]} particles, the "
                                 f"cloud {self.count}")
            return
        if name in self.PARTICLE_ARRAYS or hasattr(self, name):
            raise ValueError(f"particle array {name!r}: the cloud has an attribute of that name")
        values = np.ascontiguousarray(values)
        if values.shape[-1] != self.count:
            raise ValueError(f"particle array {name!r} has shape {values.shape}, its last axis must be the "
                             f"{self.count} particles")
        setattr(self, name, values)
        self.model_arrays.append(name)

    def take(self, mask: np.ndarray) -> dict[str, np.ndarray]:
        """Remove the particles where ``mask`` is true and return their arrays (name -> array, last axis particles)."""
        out = {}
        for name in self.particle_arrays:
            a = getattr(self, name)
            out[name] = a[..., mask]
            setattr(self, name, np.ascontiguousarray(a[..., ~mask]))
        return out

    def extend(self, parts) -> None:
        """Append particles given as dicts of arrays (from :meth:`take`, here or on another rank), in order."""
        parts = list(parts)
        if not parts:
            return
        for name in self.particle_arrays:
            a = getattr(self, name)
            setattr(self, name, np.ascontiguousarray(np.concatenate([a] + [p[name] for p in parts], axis=-1)))

    def replace(self, keep: np.ndarray | None, parts) -> None:
        """Keep the particles where ``keep`` is true (all when ``None``), then append ``parts`` (dicts of arrays
        as :meth:`take` returns them), in order: one copy of each array."""
        parts = list(parts)
        if keep is None and not parts:
            return
        for name in self.particle_arrays:
            a = getattr(self, name)
            kept = a.shape[-1] if keep is None else int(np.count_nonzero(keep))
            total = kept + sum(p[name].shape[-1] for p in parts)
            out = np.empty(a.shape[:-1] + (total,), dtype=a.dtype)
            if keep is None:
                out[..., :kept] = a
            else:
                np.compress(keep, a, axis=-1, out=out[..., :kept])
            at = kept
            for p in parts:
                b = p[name]
                out[..., at:at + b.shape[-1]] = b
                at += b.shape[-1]
            setattr(self, name, out)

    def nbytes(self) -> int:
        """Bytes held by the per-particle arrays (positions, velocities, fluid velocity seen, ids, coefficients)."""
        return sum(getattr(self, a).nbytes for a in self.particle_arrays)

    def state(self) -> dict:
        """Arrays and collision-model state for a checkpoint."""
        out = {"x": self.x, "v": self.v, "uf": self.uf, "ids": self.ids, "inv_tau_stokes": self.inv_tau_stokes,
               "re_coef": self.re_coef, "size_class": self.size_class, "collision_model": self.collisions.state()}
        if self.model_arrays:
            out["model_arrays"] = {name: getattr(self, name) for name in self.model_arrays}
        return out

    def load_state(self, d: dict) -> None:
        """Restore the checkpoint state of :meth:`state`: the per-particle arrays (``x``, ``v``, ``uf`` (3, n),
        ``ids``, ``inv_tau_stokes``, ``re_coef``, ``size_class`` (n,)) and the collision model's state.
        """
        self.x, self.v, self.uf = (np.ascontiguousarray(d[k]) for k in ("x", "v", "uf"))
        self.ids = np.asarray(d["ids"])
        self.inv_tau_stokes = np.asarray(d["inv_tau_stokes"], dtype=float)
        self.re_coef = np.asarray(d["re_coef"], dtype=float)
        self.size_class = np.asarray(d.get("size_class", np.zeros(self.ids.size)), dtype=np.int64)
        for name, values in d.get("model_arrays", {}).items():  # a collision model's per-particle state
            if name not in self.model_arrays:
                self.model_arrays.append(name)
            setattr(self, name, np.ascontiguousarray(values))
        model = d.get("collision_model", d.get("stochastic", {}))  # 'stochastic': checkpoints of earlier versions
        self.collisions.load_state(model)


def random_positions(count: int, box_length: float, diameter: float, seed: int) -> np.ndarray:
    """``count`` uniformly random, non-overlapping sphere centres in the periodic cube, (3, count) [m].

    Random sequential addition; raises ``ValueError`` with the numbers when the
    spheres cannot be placed (beyond about 30 % volume fraction the method jams).
    """
    return random_mixture_positions(np.array([count]), (diameter,), box_length, seed)


def random_mixture_positions(counts, diameters, box_length: float, seed: int) -> np.ndarray:
    """Random non-overlapping centres (3, sum(counts)) [m] of ``counts[k]`` spheres of ``diameters[k]`` [m]
    in the periodic cube, in class order (class 0's first).

    Random sequential addition, the largest spheres first (small ones fill the gaps between them; the other
    way round the large ones jam early); raises ``ValueError`` with the numbers when the spheres cannot be
    placed (beyond about 30 % volume fraction the method jams).
    """
    counts = np.asarray(counts, dtype=np.int64)
    diameters = np.asarray(diameters, dtype=np.float64)
    if counts.min(initial=0) < 0:
        raise ValueError(f"particle count = {int(counts.min())}: must be >= 0")
    if diameters.min() <= 0 or box_length <= 0:
        raise ValueError(f"diameter = {diameters.min()}, box length = {box_length}: both must be > 0 [m]")
    alpha = float(np.sum(counts * np.pi * diameters**3 / 6.0)) / box_length**3
    count = int(counts.sum())
    if alpha > 0.3:
        raise ValueError(f"{count} particles of diameter {_diameters(diameters)} m fill {alpha:.3f} of the box: "
                         f"random sequential addition cannot place more than about 0.3 (allowed: volume fraction "
                         f"<= 0.3)")
    cells = int(box_length // diameters.max())
    if cells < 3:
        raise ValueError(f"particle diameter = {diameters.max():g} m: must be at most a third of the box length "
                         f"{box_length:g} m")
    cells = min(cells, 256)
    rng = philox(seed)
    pos = np.empty((3, 0))
    radii = np.empty(0)
    tries = 0
    placed = {}
    for k in np.argsort(-diameters, kind="stable"):
        wanted = pos.shape[1] + int(counts[k])
        r = 0.5 * diameters[k]
        while pos.shape[1] < wanted:
            batch = rng.random((max(2 * (wanted - pos.shape[1]), 1024), 3))
            got, used = numba_kernels.random_nonoverlapping(
                np.concatenate([pos.T / box_length, batch]), np.concatenate([radii, np.full(len(batch), r)]),
                box_length, cells, wanted)
            tries += used - pos.shape[1]
            if got.shape[1] == pos.shape[1] or tries > 50 * count + 10_000:
                raise ValueError(f"could place only {got.shape[1]} of {count} non-overlapping particles "
                                 f"(volume fraction {alpha:.3f}) after {tries} tries")
            radii = np.concatenate([radii, np.full(got.shape[1] - pos.shape[1], r)])
            pos = got
        placed[int(k)] = (wanted - int(counts[k]), wanted)
    return np.concatenate([pos[:, placed[k][0]:placed[k][1]] for k in range(counts.size)], axis=1)


def _diameters(d: np.ndarray) -> str:
    return f"{d[0]:g}" if d.size == 1 else "/".join(f"{x:g}" for x in d)


def make_cloud(count: int, box_length: float, diameter: float, density: float, seed: int,
               name: str = "particles", mover: Mover | None = None, collisions=None,
               coupling: str = "one-way", sizes: SizeDistribution | None = None) -> ParticleCloud:
    """A cloud at rest at random non-overlapping positions (velocities are set by :meth:`ParticleCloud.initialize`).

    ``count`` particles of ``diameter`` [m] (or of the size classes ``sizes``, a
    :class:`~stocoll.particles.sizes.SizeDistribution`, their number per class rounded from its fractions and
    the classes spread over the ids at random from ``seed``) and ``density`` [kg/m^3] in the cube of side
    ``box_length`` [m]; ``mover`` and ``collisions`` default to Schiller–Naumann/tricubic/Verlet and no
    collisions; ``coupling`` ``'one-way'`` or ``'two-way'`` (``COUPLINGS``).
    """
    if sizes is None or not sizes.polydisperse:
        x = random_positions(count, box_length, diameter if sizes is None else sizes.diameters[0], seed)
        size_class = np.zeros(count, dtype=np.int64)
    else:
        per_class = sizes.counts(count)
        placed = random_mixture_positions(per_class, sizes.diameters, box_length, seed)
        size_class = shuffled_classes(per_class, seed)
        x = np.empty_like(placed)
        for k in range(sizes.classes):  # the k-th placed sphere of class c goes to the k-th id of class c
            x[:, size_class == k] = placed[:, per_class[:k].sum():per_class[:k + 1].sum()]
        diameter = sizes.largest
    z = np.zeros_like(x)
    return ParticleCloud(x=x, v=z.copy(), uf=z.copy(), ids=np.arange(count, dtype=np.int64), diameter=diameter,
                         density=density, name=name, mover=mover or Mover(),
                         collisions=collisions if collisions is not None else FreeMotion(), coupling=coupling,
                         sizes=sizes if sizes is not None and sizes.polydisperse else None, size_class=size_class)
