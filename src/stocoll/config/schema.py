"""Typed configuration: the constructor arguments of a simulation, as saved in TOML.

The physical case (``box``, ``fluid``, ``sgs``, ``forcing``, ``initial``) is
kept apart from the numerics (``numerics``) and from what the run does and
writes (``run``, ``output``). Every field states its unit, default and allowed
range; :func:`stocoll.config.load_config` turns violations into a
:class:`~stocoll.config.ConfigError` naming the parameter, its value and what
is allowed, before any work starts.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from pydantic import Field, field_validator, model_validator

from ..collisions import COLLISION_MODELS
from ..collisions.settings import StochasticConfig
from ..fields import Section
from ..fields import setting as _field
from ..fluid import FORCINGS, INITIAL_CONDITIONS, SCHEMES, SGS_MODELS
from ..kernels import KERNEL_BACKENDS
from ..particles.phase import check_cloud_names
from ..particles.motion import DRAG_LAWS, INTEGRATORS, INTERPOLATIONS, particle_count, volume_fraction
from ..particles.sizes import SizeDistribution, check_size_distribution

#: random sequential addition of non-overlapping spheres jams near this volume fraction
MAX_VOLUME_FRACTION = 0.3


def _registered(*fields_and_registries):
    """A validator that resolves each named field through its registry (the error lists the choices)."""
    registries = dict(fields_and_registries)

    def check(cls, value, info):
        registry = registries[info.field_name]
        if value not in registry:
            raise ValueError(registry.unknown_message(value, with_parameter=False))
        return value

    return field_validator(*registries)(classmethod(check))


class BoxConfig(Section):
    """The periodic cube."""

    length: float = _field(0.128, "m", "side L of the periodic cube (paper: 0.128 m)", gt=0, le=1e6,
                           allow_inf_nan=False)


class FluidConfig(Section):
    """Carrier fluid properties (paper Sect. 4: air)."""

    density: float = _field(1.17, "kg/m^3", "fluid density rho_f", gt=0, allow_inf_nan=False)
    viscosity: float = _field(1.72e-5, "Pa s", "dynamic viscosity mu_f (0 for inviscid runs)", ge=0,
                              allow_inf_nan=False)
    gravity: tuple[float, float, float] = _field(
        (0.0, 0.0, 0.0), "m/s^2", "gravitational acceleration g, e.g. [0, 0, -9.81]; the particles feel "
        "g (1 - rho_f/rho_p), and the mean pressure gradient of the periodic box balances the weight of the "
        "fluid and of the two-way coupled particles")

    @field_validator("gravity")
    @classmethod
    def _finite_gravity(cls, g):
        if not all(math.isfinite(x) and abs(x) <= 1e4 for x in g):
            raise ValueError(f"gravity = {list(g)}: every component must be finite and at most 1e4 m/s^2 in size")
        return g

    @property
    def kinematic_viscosity(self) -> float:
        """``nu = mu_f / rho_f`` [m^2/s]."""
        return self.viscosity / self.density


class SGSConfig(Section):
    """Sub-grid-scale model (paper Eq. 5)."""

    model: str = _field("smagorinsky", "-", "sub-grid model: 'smagorinsky' (LES) or 'none' (DNS)")
    constant: float = _field(0.12, "-", "Smagorinsky constant C_S (paper: 0.12)", ge=0, le=1,
                             allow_inf_nan=False)

    _names = _registered(("model", SGS_MODELS))


class ForcingConfig(Section):
    """Forcing that sustains the turbulence."""

    scheme: str = _field(
        "triggered", "-", "'triggered' (paper Eq. 4), 'linear' (Lundgren, fixed energy), 'power' (fixed injected "
        "power into the band, for the attenuation by two-way coupled particles) or 'none' (decaying)")
    target_energy: float = _field(0.135, "m^2/s^2", "turbulence kinetic energy q_f^2 to hold (paper: 0.135)",
                                  gt=0, allow_inf_nan=False)
    kappa_min: float = _field(170.0, "1/m", "lower edge of the triggered band (paper: 170)", gt=0,
                              allow_inf_nan=False)
    kappa_max: float = _field(550.0, "1/m", "upper edge of the triggered band (paper: 550)", gt=0,
                              allow_inf_nan=False)
    correlation_time: float = _field(0.026, "s", "correlation time T_trig of the Ornstein-Uhlenbeck modes of "
                                     "v_trig (not in the paper; default: the paper's T_E)", gt=0,
                                     allow_inf_nan=False)
    spectrum_exponent: float = _field(-5.0 / 3.0, "-", "v_trig shell spectrum E(k) ~ k^p inside the band",
                                      ge=-10, le=10, allow_inf_nan=False)
    amplitude: float = _field(3.0, "-", "rms of v_trig relative to the target rms velocity (not in the paper)",
                              gt=0, le=100, allow_inf_nan=False)
    relaxation_time: float = _field(0.01, "s", "linear forcing: relaxation time of q_f^2 to the target",
                                    gt=0, allow_inf_nan=False)
    power: float = _field(2.25, "m^2/s^3", "power forcing: the power injected into the band (default: the "
                          "dissipation of the paper's flow as measured)", gt=0, allow_inf_nan=False)
    seed: int = _field(1, "-", "seed of the v_trig random stream", ge=0)

    _names = _registered(("scheme", FORCINGS))

    @model_validator(mode="after")
    def _band(self):
        if self.kappa_max <= self.kappa_min:
            raise ValueError(f"kappa_max = {self.kappa_max} must be greater than kappa_min = {self.kappa_min} [1/m]")
        return self


class InitialConfig(Section):
    """Initial velocity field."""

    kind: str = _field(
        "random", "-", "'random' isotropic field, 'taylor_green' (3-D), 'taylor_green_2d', or 'rest'")
    energy: float = _field(0.135, "m^2/s^2", "random: kinetic energy of the initial field", ge=0,
                           allow_inf_nan=False)
    peak_wavenumber: float = _field(250.0, "1/m", "random: peak of E(k) ~ k^4 exp(-2 (k/k_p)^2)", gt=0,
                                    allow_inf_nan=False)
    velocity: float = _field(1.0, "m/s", "taylor_green*: velocity amplitude V0", allow_inf_nan=False)
    seed: int = _field(2, "-", "random: seed of the initial field", ge=0)

    _names = _registered(("kind", INITIAL_CONDITIONS))


class FlowTimescalesConfig(Section):
    """When the fluid time scales that collision models use are estimated: physics, apart from the output.

    The stochastic models take ``T_L`` (the Eulerian integral time ``T_E`` from
    the temporal autocorrelation of the velocity at fixed points, or
    ``L_11/u'`` until it is known) and the Taylor time. They are updated on
    this schedule whatever ``[output]`` says, so two runs that differ only in
    their output give the same particles. When these settings equal the
    output's Eulerian autocorrelation, one accumulator serves both.
    """

    every: int = _field(10, "steps", "update the time scales every this many fluid steps", ge=1)
    autocorrelation_every: int = _field(2, "steps", "sample the velocity for T_E every this many steps", ge=1)
    autocorrelation_start_time: float = _field(0.0, "s", "no sample for T_E before this time (a steady flow's "
                                               "T_E leaves the spin-up out)", ge=0, allow_inf_nan=False)
    autocorrelation_window: float = _field(0.12, "s", "longest time lag of the autocorrelation behind T_E", gt=0,
                                           allow_inf_nan=False)
    autocorrelation_points: int = _field(4096, "-", "grid points sampled for the autocorrelation behind T_E",
                                         ge=1, le=10_000_000)


class NumericsConfig(Section):
    """Numerical settings: resolution, time step, schemes, threads."""

    grid_points: int = _field(64, "-", "grid points per direction N (even; 64 in the paper)", ge=8, le=1024)
    time_step: float = _field(6.75e-4, "s", "fixed fluid time step dt_f (paper: 6.75e-4 s)", gt=0,
                              allow_inf_nan=False)
    scheme: str = _field("RK3", "-", "explicit Runge-Kutta time stepper 'RK3' or 'RK4' (integrating factor for "
                         "viscosity)")
    fft_library: Literal["fftw", "scipy"] = _field("fftw", "-", "FFT library: FFTW via pyFFTW, or scipy.fft")
    fft_planner: Literal["estimate", "measure", "patient"] = _field(
        "estimate", "-", "FFTW planning effort. 'estimate' plans are the same in every process, so a seed fixes "
        "the results; 'measure'/'patient' plans are chosen by timing (no faster here at 64^3) and may differ at "
        "round-off between processes; the plan is saved with checkpoints so a resumed run is identical")
    fft_parallelism: Literal["auto", "components", "transform"] = _field(
        "auto", "-", "'components': each thread transforms whole fields; 'transform': all threads on one "
        "transform; 'auto': components up to 96^3")
    threads: int = _field(0, "-", "threads for kernels and FFTs (0: all available cores)", ge=0, le=1024)
    decomposition: Literal["auto", "slab", "pencil"] = _field(
        "auto", "-", "layout of the grid over MPI ranks (runs under mpiexec): 'slab' (axis 0 split), 'pencil' "
        "(axes 0 and 1 split), 'auto' (slabs while each holds at least 4 planes, pencils beyond)")
    particle_substeps: int = _field(10, "-", "particle sub-steps per fluid step on the frozen field (paper: 10)",
                                    ge=1, le=1000)
    particle_sort_every: int = _field(10, "steps", "re-sort particles by grid cell every this many steps "
                                      "(0: never); sorted particles interpolate from cache", ge=0)
    cfl_warn: float | None = _field(None, "-", "warn when dt max(|u|+|v|+|w|)/dx exceeds this "
                                    "(default: the scheme's linear stability bound)", gt=0)
    cfl_abort: float | None = _field(None, "-", "stop when the CFL number exceeds this (default: 2 x cfl_warn)",
                                     gt=0)
    kernels: str = _field("numba", "-", "kernel backend of the particle side (stocoll.kernels.KERNEL_BACKENDS)")
    field_storage: Literal["float64", "float32"] = _field(
        "float64", "-", "precision in which the fluid velocity the particles interpolate is stored once per step: "
        "'float32' rounds each grid value once (relative 6e-8) and halves the stencil's memory; the "
        "interpolation's arithmetic and the particles' state stay float64")
    flow_timescales: FlowTimescalesConfig = Field(default_factory=FlowTimescalesConfig)

    _names = _registered(("scheme", SCHEMES), ("kernels", KERNEL_BACKENDS))

    @model_validator(mode="after")
    def _even(self):
        if self.grid_points % 2:
            raise ValueError(f"grid_points = {self.grid_points} must be even")
        return self


class SizeDistributionConfig(Section):
    """Size classes of a polydisperse cloud (``stocoll.particles.sizes``): diameters with number fractions, or a
    log-normal represented by ``classes`` classes of equal number fraction."""

    diameters: list[float] = _field([], "m", "diameter of each size class")
    fractions: list[float] = _field([], "-", "number fraction of each size class (they sum to 1)")
    lognormal_median: float | None = _field(None, "m", "log-normal: median diameter d_50 (instead of diameters)",
                                            gt=0, allow_inf_nan=False)
    lognormal_geometric_std: float | None = _field(None, "-", "log-normal: geometric standard deviation sigma_g",
                                                   gt=1, le=10, allow_inf_nan=False)
    classes: int = _field(8, "-", "log-normal: number of size classes of equal number fraction", ge=2, le=64)

    @model_validator(mode="after")
    def _one_kind(self):
        lognormal = (self.lognormal_median, self.lognormal_geometric_std)
        if self.diameters or self.fractions:
            if any(x is not None for x in lognormal):
                raise ValueError("give either diameters with fractions or lognormal_median with "
                                 "lognormal_geometric_std, not both")
            check_size_distribution(self.diameters, self.fractions)
        elif None in lognormal:
            raise ValueError("give diameters with fractions, or lognormal_median [m] with lognormal_geometric_std "
                             "(> 1)")
        return self

    def distribution(self) -> SizeDistribution:
        """The size classes (:class:`~stocoll.particles.sizes.SizeDistribution`)."""
        if self.diameters:
            return SizeDistribution(tuple(self.diameters), tuple(self.fractions))
        return SizeDistribution.lognormal(self.lognormal_median, self.lognormal_geometric_std, self.classes)


class ParticleCloudConfig(Section):
    """One cloud of point particles (paper Sect. 2.2, Eqs. 6–10), of one size or in size classes.

    Give the number of particles either as ``count`` or as ``volume_fraction``
    (``N = alpha_p L^3 / (pi <d_p^3> / 6)``). A ``tracer`` cloud follows the fluid
    (``tau_p -> 0``): it measures the Lagrangian integral time ``T_L`` that
    sets ``St_t`` of the other clouds. A polydisperse cloud gives ``sizes``
    instead of ``diameter``; its particles collide with each other across
    the classes.
    """

    name: str = _field("particles", "-", "name of the cloud (its output is particles_<name>.nc)",
                       pattern=r"^[A-Za-z0-9_.+-]{1,32}$")
    tracer: bool = _field(False, "-", "fluid tracers (tau_p -> 0); density, drag and integrator are ignored")
    diameter: float = _field(6.56e-4, "m", "particle diameter d_p (paper: 656 um); with sizes, the largest class's",
                             gt=0, allow_inf_nan=False)
    sizes: SizeDistributionConfig | None = _field(None, "-", "size classes of a polydisperse cloud (instead of "
                                                  "diameter)")
    density: float = _field(25.0, "kg/m^3", "particle density rho_p (paper case I: 25)", gt=0, allow_inf_nan=False)
    count: int | None = _field(None, "-", "number of particles", ge=1, le=100_000_000)
    volume_fraction: float | None = _field(None, "-", "volume fraction alpha_p (instead of count)", gt=0, le=0.3,
                                           allow_inf_nan=False)
    drag: str = _field("schiller_naumann", "-", "drag law: 'schiller_naumann' (Eq. 10) or 'stokes'")
    interpolation: str = _field(
        "tricubic", "-", "fluid velocity at the particle: 'tricubic' (third order, the paper's DPS) or 'trilinear'")
    integrator: str = _field(
        "verlet", "-", "'verlet' (the paper's) or 'exponential' (exact for a frozen fluid velocity and tau_p)")
    initial_velocity: Literal["fluid", "zero"] = _field("fluid", "-",
                                                        "initial velocity: the fluid velocity seen, or zero")
    collisions: str = _field(
        "none", "-", "particle-particle collisions: 'none', 'dps' (deterministic hard spheres, paper Sect. 2.3), "
        "or a stochastic model 'sop' (Eq. 15), 'csop' (Eq. 30), 'neighbour' (the LFA with a real neighbour as the "
        "partner), 'pairs' (random pairs of each grid cell, both updated), 'csop-acceleration' (CSOP's partner "
        "conditioned on the fluid velocity seen and its rate of change along the path) or 'csop-fluid-acceleration' "
        "(conditioned on the fluid velocity seen and the fluid's own acceleration Du/Dt there) set in "
        "[particles.stochastic]")
    restitution: float = _field(1.0, "-", "restitution coefficient e_c of the collisions (paper: 1, elastic)",
                                ge=0, le=1, allow_inf_nan=False)
    coupling: Literal["one-way", "two-way"] = _field(
        "one-way", "-", "'one-way' (the paper's: the fluid moves the particles) or 'two-way' (their drag acts "
        "back on the fluid, so the flow is the cloud's own)")
    seed: int = _field(3, "-", "seed of the initial positions", ge=0)
    stochastic: StochasticConfig = Field(default_factory=StochasticConfig)

    _names = _registered(("drag", DRAG_LAWS), ("interpolation", INTERPOLATIONS), ("integrator", INTEGRATORS),
                         ("collisions", COLLISION_MODELS))

    @property
    def is_stochastic(self) -> bool:
        """Whether the collision model draws fictitious partners (its ``[particles.stochastic]`` applies)."""
        return bool(COLLISION_MODELS[self.collisions].stochastic)

    @model_validator(mode="after")
    def _how_many(self):
        if (self.count is None) == (self.volume_fraction is None):
            raise ValueError(f"cloud {self.name!r}: give exactly one of count and volume_fraction")
        if self.tracer and self.collisions != "none":
            raise ValueError(f"cloud {self.name!r}: tracers do not collide (collisions = {self.collisions!r}; "
                             f"allowed for tracers: 'none')")
        if self.sizes is not None:
            largest = self.sizes.distribution().largest
            if "diameter" in self.model_fields_set and self.diameter != largest:
                raise ValueError(f"cloud {self.name!r}: give diameter = {self.diameter:g} m or sizes, not both (with "
                                 f"sizes, diameter is the largest class's, {largest:g} m)")
            self.__dict__["diameter"] = largest  # as the cloud's: a saved configuration reads back the same
            if self.tracer:
                raise ValueError(f"cloud {self.name!r}: tracers have no size (sizes given; allowed for tracers: "
                                 f"none)")
            if self.is_stochastic and self.stochastic.estimates == "cells":
                raise ValueError(f"cloud {self.name!r}: stochastic.estimates = 'cells' with size classes: the "
                                 f"estimates per cell are of one class (allowed with sizes: 'global')")
        if self.tracer and self.coupling == "two-way":
            raise ValueError(f"cloud {self.name!r}: tracers have no mass to act on the fluid (coupling = "
                             f"'two-way'; allowed for tracers: 'one-way')")
        check = getattr(COLLISION_MODELS[self.collisions], "check_config", None)
        if check is not None:  # what the collision model can refuse from the settings alone
            check(self)
        return self

    @property
    def size_distribution(self) -> SizeDistribution:
        """The cloud's size classes (one class of ``diameter`` without ``sizes``)."""
        return self.sizes.distribution() if self.sizes is not None else SizeDistribution.monodisperse(self.diameter)

    @property
    def largest_diameter(self) -> float:
        """The largest particle diameter [m] (``diameter`` without ``sizes``)."""
        return self.diameter if self.sizes is None else self.size_distribution.largest

    def particle_count(self, box_length: float) -> int:
        """``count``, or the count of ``volume_fraction`` in the cube of side ``box_length`` [m] (with size
        classes, of their mean particle volume)."""
        if self.count is not None:
            return self.count
        d = self.diameter if self.sizes is None else self.size_distribution.mean_volume_diameter()
        return particle_count(self.volume_fraction, box_length, d)

    def volume_fraction_of(self, box_length: float) -> float:
        """The volume fraction ``alpha_p`` of the cloud's spheres in the cube of side ``box_length`` [m]."""
        n = self.particle_count(box_length)
        if self.sizes is None:
            return volume_fraction(n, box_length, self.diameter)
        sizes = self.size_distribution
        return float(np.sum(sizes.counts(n) * np.pi * np.asarray(sizes.diameters) ** 3 / 6.0)) / box_length**3


class Schedule(Section):
    """When a periodic action happens: every ``every`` steps (or ``every_time`` seconds), from a start.

    ``every = 0`` switches the action off. ``every_time`` is rounded to a whole
    number of steps (at least 1). Actions happen at steps ``n`` with
    ``n >= start`` and ``n % every == 0``.
    """

    every: int = _field(0, "steps", "interval in steps (0: off)", ge=0)

    @model_validator(mode="before")
    @classmethod
    def _from_int(cls, v):
        # ``statistics = 10`` is shorthand for ``statistics = {every = 10}``
        if isinstance(v, int) and not isinstance(v, bool):
            return {"every": v}
        return v

    every_time: float | None = _field(None, "s", "interval in simulated seconds (overrides 'every')", gt=0)
    start_time: float = _field(0.0, "s", "no action before this simulated time", ge=0, allow_inf_nan=False)

    def interval(self, dt: float) -> int:
        """Steps between actions for the fluid time step ``dt`` [s]: ``every``, or ``every_time / dt`` rounded
        (at least 1) when ``every_time`` is given; 0: off.
        """
        if self.every_time is not None:
            return max(1, int(round(self.every_time / dt)))
        return self.every

    def first_step(self, dt: float) -> int:
        """First step at which the action may happen for the time step ``dt`` [s]: ``ceil(start_time / dt)``."""
        return int(math.ceil(self.start_time / dt - 1e-9))

    def due(self, step: int, dt: float) -> bool:
        """Whether the action happens at ``step``: on, ``step >= first_step(dt)`` and ``step % interval(dt) == 0``."""
        n = self.interval(dt)
        return n > 0 and step >= self.first_step(dt) and step % n == 0


def _schedule(every: int = 0, **kw):
    return Field(default_factory=lambda: Schedule(every=every, **kw))


class OutputConfig(Section):
    """What is written, and when (all schedules in the same vocabulary, see :class:`Schedule`)."""

    statistics: Schedule = _schedule(10)
    spectra: Schedule = _schedule(100)
    snapshots: Schedule = _schedule(0)
    checkpoint: Schedule = _schedule(500)
    progress: Schedule = _schedule(50)
    nan_check: Schedule = _schedule(1)
    autocorrelation: Schedule = _schedule(2)
    autocorrelation_window: float = _field(0.12, "s", "longest time lag of the Eulerian autocorrelation (T_E)",
                                           gt=0, allow_inf_nan=False)
    autocorrelation_points: int = _field(4096, "-", "grid points sampled for the Eulerian autocorrelation",
                                         ge=1, le=10_000_000)
    particle_statistics: Schedule = _schedule(10)
    particle_snapshots: Schedule = _schedule(0)
    snapshot_format: Literal["xdmf", "netcdf", "both"] = _field(
        "both", "-", "snapshots as HDF5 with an XDMF index (ParaView opens the series over time), as CF netCDF "
        "files (xarray), or both")
    particle_autocorrelation: Schedule = _schedule(2)
    particle_autocorrelation_window: float = _field(0.2, "s", "longest time lag of the Lagrangian "
                                                    "autocorrelation of the fluid velocity seen", gt=0,
                                                    allow_inf_nan=False)
    particle_autocorrelation_samples: int = _field(2048, "-", "particles per cloud followed for the Lagrangian "
                                                   "autocorrelation", ge=1, le=10_000_000)
    pair_statistics: Schedule = _schedule(50)
    pair_reference_particles: int = _field(20_000, "-", "particles per cloud (the lowest ids) taken as centres for "
                                           "g(r), <|w_r|>(r) and the collision kernel", ge=1, le=100_000_000)
    pdf_start_time: float = _field(0.25, "s", "particle PDFs, collision PDFs and running collision means are "
                                   "accumulated after this time", ge=0,
                                   allow_inf_nan=False)
    averages_start_time: float = _field(0.25, "s", "time after which the run summary averages statistics "
                                        "(spin-up excluded; paper: 10 T_E = 0.25 s)", ge=0,
                                        allow_inf_nan=False)


class RunConfig(Section):
    """Stop criterion and where output goes."""

    stop_time: float | None = _field(None, "s", "simulated time to stop at", gt=0, allow_inf_nan=False)
    stop_steps: int | None = _field(None, "steps", "number of steps to stop after", ge=1)
    output_dir: str = _field("runs", "-", "parent folder of run directories")

    @model_validator(mode="after")
    def _stop(self):
        if self.stop_time is None and self.stop_steps is None:
            raise ValueError("no stop criterion: set run.stop_time [s] or run.stop_steps; a run without one "
                             "would never end")
        return self


class SimulationConfig(Section):
    """A whole simulation: case, numerics, run and output."""

    name: str = _field("run", "-", "name of the case; run directories are named after it",
                       pattern=r"^[A-Za-z0-9_.+-]{1,64}$")
    description: str = _field("", "-", "free text")
    box: BoxConfig = Field(default_factory=BoxConfig)
    fluid: FluidConfig = Field(default_factory=FluidConfig)
    sgs: SGSConfig = Field(default_factory=SGSConfig)
    forcing: ForcingConfig = Field(default_factory=ForcingConfig)
    initial: InitialConfig = Field(default_factory=InitialConfig)
    numerics: NumericsConfig = Field(default_factory=NumericsConfig)
    run: RunConfig = Field(default_factory=lambda: RunConfig(stop_time=0.5))
    output: OutputConfig = Field(default_factory=OutputConfig)
    particles: list[ParticleCloudConfig] = Field(default_factory=list)

    @model_validator(mode="after")
    def _unique_clouds(self):
        check_cloud_names(c.name for c in self.particles)
        two_way = [c for c in self.particles if c.coupling == "two-way"]
        models = sorted({c.collisions for c in two_way})
        if len(models) > 1:
            raise ValueError(
                f"two-way coupled clouds {', '.join(repr(c.name) for c in two_way)} use different collision models "
                f"({', '.join(models)}): each acts on the one flow, so they are not separate experiments on it; "
                f"run each model as its own case (allowed: two-way clouds that share one collision model, and "
                f"one-way clouds beside them, which see the coupled flow)")
        L = self.box.length
        substeps = self.numerics.particle_substeps
        for c in self.particles:
            every = c.stochastic.collide_every if c.is_stochastic else 1
            if substeps % every:
                allowed = ", ".join(str(k) for k in range(1, substeps + 1) if substeps % k == 0)
                raise ValueError(f"cloud {c.name!r}: stochastic.collide_every = {every} does not divide "
                                 f"numerics.particle_substeps = {substeps}: each fluid step would collide its pairs "
                                 f"at other sub-steps; allowed: {allowed}")
            d = c.largest_diameter
            if d * 3 > L:
                raise ValueError(f"cloud {c.name!r}: diameter = {d:g} m is more than a third of the box "
                                 f"(box.length = {L:g} m); allowed: diameter < {L / 3:.4g} m")
            alpha = c.volume_fraction_of(L)
            if alpha > MAX_VOLUME_FRACTION:
                mean = c.size_distribution.mean_volume_diameter()
                raise ValueError(f"cloud {c.name!r}: count = {c.particle_count(L)} particles of "
                                 f"{c.size_distribution.describe()} fill a volume fraction {alpha:.4g} of the box; "
                                 f"random non-overlapping placement reaches at most {MAX_VOLUME_FRACTION} (allowed: "
                                 f"count <= {int(MAX_VOLUME_FRACTION * L**3 / (math.pi * mean**3 / 6))})")
        return self

    @property
    def total_steps(self) -> int:
        """Steps the run takes: the first of ``stop_steps`` and ``ceil(stop_time / dt)``."""
        dt = self.numerics.time_step
        candidates = []
        if self.run.stop_steps is not None:
            candidates.append(self.run.stop_steps)
        if self.run.stop_time is not None:
            candidates.append(int(math.ceil(self.run.stop_time / dt - 1e-9)))
        return min(candidates)
