"""The simulation: components built from a config, the step loop, output and restart.

Order of work in :meth:`Simulation.run` (written once, here):

0. at step 0 only: statistics, spectra and snapshot of the initial field;
1. particles: every cloud advanced over ``dt`` in ``particle_substeps`` sub-steps
   on the fluid velocity at ``t_n``, frozen (one-way coupling; re-sorted by
   cell every ``particle_sort_every`` steps), its collision records handed
   to its recorder;
   then ``fluid.step()`` (forcing update, Runge–Kutta stages; records the CFL
   number; reuses the physical velocity of the particle step);
2. CFL check: warning above ``cfl_warn``, :class:`~stocoll.fluid.SimulationDiverged` above ``cfl_abort``;
3. NaN/Inf check (schedule ``nan_check``);
4. Eulerian autocorrelation samples (``numerics.flow_timescales`` for the
   collision models, ``output.autocorrelation`` for the output; one sampler
   when their settings agree);
5. the fluid time scales fed to the collision models (``numerics.flow_timescales.every``):
   physics, on a schedule of its own, so the output never changes the particles;
6. statistics, spectra, snapshots; particle statistics, autocorrelation
   samples and PDFs (their ``output`` schedules);
7. progress line (schedule ``progress``);
8. checkpoint (schedule ``checkpoint``, and always at the end or on Ctrl-C).

Every schedule is a function of the step index alone, so a checkpoint that
restores the fluid, the forcing's random stream and state, the
autocorrelation accumulators and the recorded time series restores the
schedules too: a resumed run is bit-for-bit the uninterrupted one.
"""

from __future__ import annotations

import contextlib
import logging
import platform
import signal
import socket
import sys
import threading
import time as _time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from . import __version__
from .backend import make_backend
from .collisions import COLLISION_MODELS
from .config import ConfigError, SimulationConfig, config_to_toml, load_config
from .config.loading import validate_toml
from .derived import cfl_estimate, preflight
from .fluid import FORCINGS, INITIAL_CONDITIONS, SGS_MODELS, FluidSolver, SimulationDiverged
from .fluid import cfl_bound
from .grid import PeriodicBox, SpectralGrid
from .config.changes import config_differences, physics_differences
from .io import TimeSeries, load_checkpoint, save_checkpoint
from .io.atomic import atomic_write
from .io.jsonfile import write_json
from .io.rundir import claim_run_directory, default_run_directory
from .io.snapshots import Snapshots
from .kernels import kernel_backend
from .parallel import world
from .particles import Mover, ParticleCloud, ParticlePhase, make_cloud, stokes_time
from .particles.domain import MARGIN, BlockDomain
from .statistics.fluid import FLUID_VARIABLES, EulerianAutocorrelation, FluidStatistics, energy_spectrum
from .statistics.recorder import CloudRecorder
from .threads import set_threads

__all__ = ["Simulation", "RunError", "ResumeError", "FlowTimescales", "build_cloud", "check_ranks"]

log = logging.getLogger("stocoll")

CHECKPOINT_NAME = "checkpoint.npz"
STATISTICS_NAME = "statistics.nc"
CONFIG_NAME = "config.toml"
#: statistics that are running estimates over the whole run: summaries report their final value
RUNNING_ESTIMATES = ("eulerian_integral_time",)
#: exit status of a run stopped by a signal: 128 + the signal's number (130 for Ctrl-C)
SIGNALS = (signal.SIGINT, signal.SIGTERM)


def check_ranks(config: SimulationConfig, comm) -> None:
    """Refuse, before any work, what does not run on ``comm.size`` MPI ranks: a (registered) collision model
    that does not declare ``runs_on_ranks``, a decomposition that does not fit the grid (``ConfigError``)."""
    if comm.size <= 1:
        return
    from .backend.distributed import DecompositionError, process_grid

    for i, cc in enumerate(config.particles):
        model = COLLISION_MODELS.resolve(cc.collisions)
        if not getattr(model, "runs_on_ranks", False):
            raise ConfigError(
                f"particles.{i}.collisions = {cc.collisions!r} (cloud {cc.name!r}) does not run on several MPI "
                f"ranks (started on {comm.size}; the model does not declare runs_on_ranks = True). Run this case "
                f"without mpiexec.")
    n = config.numerics
    try:
        process_grid(n.decomposition, comm.size, n.grid_points)
    except DecompositionError as err:
        raise ConfigError(str(err)) from None
    # the flow's CFL estimate, plus the fastest Stokes terminal velocity tau_p |g'| (an upper bound on settling)
    g = float(np.linalg.norm(config.fluid.gravity))
    settling = max((stokes_time(cc.density, cc.largest_diameter, config.fluid.viscosity) * g
                    * abs(1.0 - config.fluid.density / cc.density) for cc in config.particles if not cc.tracer),
                   default=0.0)
    cells = cfl_estimate(config) + n.time_step * settling * n.grid_points / config.box.length
    if config.particles and cells > MARGIN:
        raise ConfigError(
            f"numerics.time_step = {n.time_step:g} s: a particle moving with this flow may cross {cells:.3g} grid "
            f"cells in one fluid step (the CFL estimate dt max(|u|+|v|+|w|)/dx, plus dt tau_p |g'|/dx of the "
            f"fastest settling cloud), more than the {MARGIN} cell of displacement the velocity's ghost layer "
            f"allows on {comm.size} ranks; allowed: time_step below {n.time_step * MARGIN / cells:.3g} s")


def _on_root(comm, action):
    """``action()`` on rank 0, its result on every rank; an exception there is raised on every rank."""
    result, error = None, None
    if comm.is_root:
        try:
            result = action()
        except Exception as err:  # noqa: BLE001 - re-raised on every rank below
            error = err
    if comm.size > 1:
        result, error = comm.bcast((result, error if error is None else (type(error), str(error))))
        if error is not None and not comm.is_root:
            kind, message = error
            error = kind(message) if isinstance(kind, type) and issubclass(kind, Exception) else RuntimeError(message)
    if error is not None:
        raise error
    return result


class ResumeError(ValueError):
    """A run directory whose configuration no longer matches its checkpoint (the message names the settings)."""


class RunError(RuntimeError):
    """A run that failed while running; the message says what failed and what to do."""


def build_sgs(config: SimulationConfig, box: PeriodicBox):
    """The sub-grid model named by ``sgs.model``."""
    return SGS_MODELS[config.sgs.model].from_config(config.sgs, box.spacing)


def build_forcing(config: SimulationConfig):
    """The forcing scheme named by ``forcing.scheme``."""
    return FORCINGS[config.forcing.scheme].from_config(config.forcing)


def build_initial_field(config: SimulationConfig, grid: SpectralGrid, backend) -> np.ndarray:
    """Fourier coefficients of the initial field named by ``initial.kind``."""
    return INITIAL_CONDITIONS[config.initial.kind](grid, config.initial, backend)


def build_cloud(cc, config: SimulationConfig) -> ParticleCloud:
    """A cloud from its ``[[particles]]`` table: random non-overlapping positions, its mover and collision
    model resolved through their registries, kernel coefficients from the fluid."""
    mover = Mover(cc.drag, cc.interpolation, cc.integrator, tracer=cc.tracer)
    model = COLLISION_MODELS[cc.collisions].from_config(cc)
    try:
        cloud = make_cloud(cc.particle_count(config.box.length), config.box.length, cc.diameter, cc.density, cc.seed,
                           name=cc.name, mover=mover, collisions=model,
                           sizes=cc.size_distribution if cc.sizes is not None else None)
    except ValueError as err:  # the placement failed: the config asks for what cannot be placed
        raise ConfigError(f"particles {cc.name!r}: {err}") from None
    cloud.initial_velocity = cc.initial_velocity
    cloud.coupling = cc.coupling
    cloud.set_fluid(config.fluid.density, config.fluid.viscosity)
    return cloud


class FlowTimescales:
    """The fluid's time scales fed to the collision models, on their own schedule (``numerics.flow_timescales``).

    ``T_L`` is the Eulerian integral time ``T_E`` from ``autocorrelation`` (an
    :class:`~stocoll.statistics.fluid.EulerianAutocorrelation`), or the large-eddy
    time ``L_11/u'`` while ``T_E`` is not yet known: until the autocorrelation has
    fallen below ``1/e`` or its window is full, the integral over the lags so far
    is a fraction of ``T_E`` (a first sample a few steps after its start would give a
    time far too short, and with it a far too large ``St_t``); the Taylor time
    ``lambda/u'`` serves Zaichik's ``z``.
    """

    def __init__(self, settings, autocorrelation: EulerianAutocorrelation, first_sample: int):
        self.every = settings.every
        self.autocorrelation = autocorrelation
        self.first_sample = first_sample
        self.statistics = FluidStatistics(autocorrelation)

    @staticmethod
    def first_sample(settings, dt: float) -> int:
        """First step at which the autocorrelation samples (as :meth:`~stocoll.config.Schedule.first_step`)."""
        return int(np.ceil(settings.autocorrelation_start_time / dt - 1e-9))

    @staticmethod
    def separate_autocorrelation(settings, grid_points: int, dt: float) -> EulerianAutocorrelation:
        """An Eulerian autocorrelation of its own, as ``numerics.flow_timescales`` says."""
        lags = int(round(settings.autocorrelation_window / (settings.autocorrelation_every * dt))) + 1
        return EulerianAutocorrelation(grid_points, settings.autocorrelation_points, settings.autocorrelation_every,
                                       lags, dt)

    def due(self, step: int) -> bool:
        """Whether the time scales are updated at ``step`` (every ``numerics.flow_timescales.every`` steps)."""
        return step % self.every == 0

    def sample_due(self, step: int) -> bool:
        """Whether the Eulerian autocorrelation samples at ``step`` (from its first sample, on its interval)."""
        return step >= self.first_sample and step % self.autocorrelation.interval == 0

    def _integral_time_known(self) -> bool:
        """Whether the autocorrelation holds ``T_E``: its window is full or it fell below ``1/e``."""
        ac = self.autocorrelation
        if ac.samples >= ac.lags:
            return True
        _, r = ac.correlation()
        return bool(r.size and np.nanmin(r) < np.exp(-1.0))

    def compute(self, fluid) -> tuple[float, float, dict]:
        """``(T_L [s], Taylor time [s], the fluid statistics they come from)``."""
        values = self.statistics.compute(fluid)
        t_l = values.get("eulerian_integral_time", np.nan) if self._integral_time_known() else np.nan
        if not (np.isfinite(t_l) and t_l > 0):
            t_l = values.get("eddy_turnover_time", np.nan)
        return float(t_l), float(values.get("taylor_time", np.nan)), values


@dataclass
class Timers:
    """Wall-clock seconds spent per part of the loop."""

    fluid: float = 0.0
    particles: float = 0.0
    statistics: float = 0.0
    output: float = 0.0
    checkpoint: float = 0.0

    def as_dict(self) -> dict:
        return {"fluid": self.fluid, "particles": self.particles, "statistics": self.statistics,
                "output": self.output, "checkpoint": self.checkpoint}


class Simulation:
    """A configured simulation with its run directory.

    Parameters
    ----------
    config : SimulationConfig, path-like or preset name
    run_dir : path-like, optional
        Where everything is written. Default: ``<output_dir>/<name>-<UTC time>``.
    write : bool
        False for an in-memory run (no files; for tests and notebooks).
    clouds : sequence of ParticleCloud, optional
        The particle clouds as components (each with its mover and collision
        model), instead of those of ``config.particles``.
    forcing, sgs : optional
        A forcing scheme (:data:`stocoll.fluid.FORCINGS`) and a sub-grid model
        (:data:`stocoll.fluid.SGS_MODELS`) as components, instead of the config's.
    overwrite : bool
        A non-empty ``run_dir`` is refused (a run never writes over another); with
        ``overwrite`` its old contents are moved aside to ``<run_dir>.replaced-<time>``.

    Notes
    -----
    Components passed directly are not in the run directory's ``config.toml``:
    :meth:`resume` then needs them again.
    """

    def __init__(self, config: SimulationConfig | str | Path, run_dir: str | Path | None = None,
                 write: bool = True, *, clouds=None, forcing=None, sgs=None, overwrite: bool = False,
                 _wisdom: bytes | None = None, _resume: bool = False):
        self.comm = world()
        if not isinstance(config, SimulationConfig):
            config = load_config(config)
        check_ranks(config, self.comm)
        self.preflight = preflight(config)
        if self.preflight.errors:  # before any work: what cannot run
            raise ConfigError("configuration cannot run:\n" + "\n".join(f"  {e}" for e in self.preflight.errors))
        self.config = config
        self.write = write
        n = config.numerics
        self.threads = set_threads(n.threads or None)
        self.box = PeriodicBox(config.box.length, n.grid_points)
        self.grid = SpectralGrid(self.box)  # the whole grid; the solver works on this rank's block of it
        if self.comm.size > 1:
            from .backend.distributed import DistributedBackend

            self.backend = DistributedBackend(self.grid, self.comm, n.decomposition, planner=n.fft_planner)
        else:
            self.backend = make_backend(self.grid, library=n.fft_library, threads=self.threads,
                                        planner=n.fft_planner, wisdom=_wisdom, parallelism=n.fft_parallelism)
        block = self.backend.grid
        self.kernels = kernel_backend(n.kernels)
        self.fluid = FluidSolver(block, self.backend, config.fluid.kinematic_viscosity,
                                 sgs if sgs is not None else build_sgs(config, self.box),
                                 forcing if forcing is not None else build_forcing(config), n.scheme, n.time_step)
        self.fluid.set_state(build_initial_field(config, block, self.backend))
        if clouds is None:
            clouds = [build_cloud(cc, config) for cc in config.particles]
        self.particles = None
        if clouds:
            for c in clouds:  # the configuration's gravity, for clouds built here or given
                c.set_body_force(config.fluid.gravity, config.fluid.density)
            domain = None
            if self.comm.size > 1:
                try:
                    domain = BlockDomain(self.comm, self.backend.physical_blocks, n.grid_points, self.box.length,
                                         interpolations=[c.mover.codes[0] for c in clouds])
                except ValueError as err:  # blocks thinner than the velocity's ghost layer
                    raise ConfigError(f"numerics.grid_points = {n.grid_points} on {self.comm.size} ranks "
                                      f"(numerics.decomposition = {n.decomposition!r}): {err}") from None
            self.particles = ParticlePhase(clouds, length=self.box.length, grid_points=n.grid_points,
                                           dt=n.time_step, substeps=n.particle_substeps,
                                           sort_every=n.particle_sort_every, kernels=self.kernels, domain=domain,
                                           field_storage=n.field_storage)
        #: particles of each cloud over all ranks (the count never changes: particles only migrate)
        self.cloud_counts = {c.name: int(self.comm.allreduce_sum(c.count)) for c in (self.particles or [])}
        if self.particles is not None:
            self.particles.initialize(self.fluid.velocity())
            for cloud in self.particles:
                cloud.recorder = CloudRecorder(cloud, config.output, n.time_step, self.box.length,
                                               count=self.cloud_counts[cloud.name])
        self._last_particle_sample = 0
        self.total_steps = config.total_steps
        bound = cfl_bound(self.fluid.tableau, self.grid)
        self.cfl_warn = n.cfl_warn if n.cfl_warn is not None else bound
        self.cfl_abort = n.cfl_abort if n.cfl_abort is not None else 2.0 * self.cfl_warn
        self.cfl_warned = False
        out = config.output
        ac = out.autocorrelation
        interval = ac.interval(n.time_step)
        self.autocorrelation = None
        if interval > 0:
            lags = int(round(out.autocorrelation_window / (interval * n.time_step))) + 1
            self.autocorrelation = EulerianAutocorrelation(n.grid_points, out.autocorrelation_points, interval,
                                                           lags, n.time_step)
        self.statistics = FluidStatistics(self.autocorrelation)
        self.timescales = self._flow_timescales()
        self._timescale_values = (-1, None)
        self.series = TimeSeries(FLUID_VARIABLES)
        self.timers = Timers()
        self.run_dir = None
        if write:
            if _resume:
                self.run_dir = Path(run_dir)
            elif run_dir is None:
                self.run_dir = _on_root(self.comm, lambda: default_run_directory(config.run.output_dir, config.name))
            else:
                self.run_dir = _on_root(self.comm, lambda: claim_run_directory(run_dir, overwrite))
        #: whether this process writes the files (rank 0 of several; every rank computes)
        self.writes = write and self.comm.is_root
        self.snapshots = (Snapshots(self.run_dir / "snapshots", config.output.snapshot_format, self.box.spacing)
                          if self.writes else None)
        self._stop_requested = 0  # the signal that asked the run to stop, or 0
        self._checkpoint_step: int | None = None  # the step of the last checkpoint written

    def _flow_timescales(self) -> FlowTimescales | None:
        """The estimator of the fluid time scales for the collision models that need them (one Eulerian
        autocorrelation with the output's when their settings agree)."""
        if self.particles is None or not any(c.collisions.needs_flow_timescales for c in self.particles):
            return None
        ft, dt, out = self.config.numerics.flow_timescales, self.config.numerics.time_step, self.config.output
        ac = self.autocorrelation
        same = (ac is not None and out.autocorrelation.interval(dt) == ft.autocorrelation_every
                and out.autocorrelation.first_step(dt) == FlowTimescales.first_sample(ft, dt)
                and out.autocorrelation_window == ft.autocorrelation_window
                and out.autocorrelation_points == ft.autocorrelation_points)
        if not same:
            ac = FlowTimescales.separate_autocorrelation(ft, self.box.points, dt)
        return FlowTimescales(ft, ac, FlowTimescales.first_sample(ft, dt))

    # ------------------------------------------------------------------ info
    def __repr__(self) -> str:
        return self.summary()

    def summary(self) -> str:
        """Multi-line human-readable description of the run: box, fluid, sub-grid model, forcing, initial field,
        each particle cloud, numerics, stop criterion and CFL limits, and the output directory.
        """
        c, f = self.config, self.fluid
        lines = [
            f"Simulation {c.name!r}: {c.description}",
            f"  box        L = {self.box.length:g} m, {self.box.points}^3 points, dx = {self.box.spacing:.4g} m",
            f"  fluid      rho_f = {c.fluid.density:g} kg/m^3, mu_f = {c.fluid.viscosity:g} Pa s, "
            f"nu = {f.viscosity:.4g} m^2/s",
            f"  sgs        {c.sgs.model}" + (f" (C_S = {c.sgs.constant:g})" if c.sgs.model != "none" else ""),
            f"  forcing    {f.forcing.describe()}",
            f"  initial    {c.initial.kind}",
            *[f"  particles  {cl.name}: {self.cloud_counts[cl.name]} " + ("tracers" if cl.mover.tracer else
              f"x {cl.size_distribution.describe()}, rho_p = {cl.density:g} kg/m^3, tau_St = "
              f"{cl.stokes_time(c.fluid.viscosity):.4g} s" + (" (largest)" if cl.polydisperse else "")
              + f", {cl.mover.describe()}") + f"; {cl.collisions.describe()}"
              for cl in (self.particles or [])],
            f"  numerics   {f.tableau.name} with exact viscous integrating factor, dt = {f.dt:g} s, "
            f"2/3 dealiasing (|n_i| <= {self.grid.dealias_cutoff}), FFT {self.backend.describe()}"
            + (f"; particles read the field in {self.config.numerics.field_storage}"
               if self.config.numerics.field_storage != "float64" else ""),
            f"  run        {self.total_steps} steps to t = {self.total_steps * f.dt:g} s; "
            f"CFL warn {self.cfl_warn:.3g}, abort {self.cfl_abort:.3g}",
        ]
        if self.comm.size > 1:
            lines.append(f"  ranks      {self.comm.size} MPI ranks; particles by block "
                         f"({self.particles.domain.describe() if self.particles is not None else 'none'})")
        if self.run_dir is not None:
            lines.append(f"  output     {self.run_dir}")
        return "\n".join(lines)

    # ------------------------------------------------------------- restart
    @classmethod
    def resume(cls, run_dir: str | Path, **components) -> "Simulation":
        """Rebuild a simulation from ``run_dir`` (its config and checkpoint) where it stopped; ``components``
        (``clouds``, ``forcing``, ``sgs``) as given to the run that wrote it, if it was given any."""
        run_dir = Path(run_dir)
        cfg_path = run_dir / CONFIG_NAME
        if not cfg_path.is_file():
            raise FileNotFoundError(f"{run_dir} is not a run directory: no {CONFIG_NAME}")
        state = load_checkpoint(run_dir / CHECKPOINT_NAME)
        config = load_config(cfg_path)
        saved = state.get("run", {}).get("config")
        previous = validate_toml(saved, f"the configuration saved in {run_dir / CHECKPOINT_NAME}") if saved else config
        changed = physics_differences(previous, config)
        if changed:
            raise ResumeError(
                f"{cfg_path} differs from the configuration its checkpoint was computed with, in physics settings: "
                + "; ".join(f"{k} = {b!r} (checkpoint: {a!r})" for k, a, b in changed[:8])
                + (f"; and {len(changed) - 8} more" if len(changed) > 8 else "")
                + ". A resumed run may change only execution settings (numerics.threads, fft_parallelism, "
                  "particle_sort_every, cfl_warn, cfl_abort; [output]; [run]): restore these keys, or start a new "
                  "run with them")
        for key, a, b in config_differences(previous, config):
            log.info("resume: %s = %r (was %r)", key, b, a)
        wisdom = state.get("run", {}).get("fft_wisdom") or None
        sim = cls(config, run_dir=run_dir, _wisdom=wisdom, _resume=True, **components)
        sim.load_state(state, previous)
        return sim

    def state(self) -> dict:
        """Checkpoint state (a dict of arrays and values): the fluid's coefficients ``c`` (3, N, N, N//2+1) [m/s],
        time [s] and step; the forcing's state; the recorded time series; the package version, CFL warning flag,
        FFT wisdom and resolved configuration (TOML); the Eulerian autocorrelations; the particle phase and each
        cloud's recorder.
        """
        f = self.fluid
        ranks = self.comm.size > 1
        c = self.backend.gather_spectral(f.c) if ranks else f.c
        wholes = [self.particles.domain.gathered(cl) for cl in self.particles] if self.particles is not None else []
        if not self.comm.is_root:
            return None  # rank 0 holds the whole state; the others gave their parts
        d = {
            "fluid": {"c": c, "time": f.time, "step": f.step_index},
            "forcing": f.forcing.state(),
            "series": self.series.state(),
            "run": {"version": __version__, "cfl_warned": self.cfl_warned, "fft_wisdom": self.backend.export_wisdom(),
                    "config": config_to_toml(self.config)},
        }
        if self.autocorrelation is not None:
            d["autocorrelation"] = self.autocorrelation.state()
        if self.timescales is not None and self.timescales.autocorrelation is not self.autocorrelation:
            d["timescale_autocorrelation"] = self.timescales.autocorrelation.state()
        if self.particles is not None:
            p = self.particles.state()
            if ranks:  # every cloud whole, ordered by particle id
                p.update({w.name: w.state() for w in wholes})
            p["last_sample_step"] = self._last_particle_sample
            for cloud in self.particles:
                p[cloud.name].update(cloud.recorder.state())
            d["particles"] = p
        return d

    def load_state(self, state: dict, previous: SimulationConfig | None = None) -> None:
        """Restore :meth:`state`; ``previous`` the configuration it was written with (for the output
        settings that may have changed since)."""
        fl = state["fluid"]
        c = np.asarray(fl["c"])
        if self.comm.size > 1:  # this rank's block of the whole field the checkpoint holds
            c = c[(slice(None),) + self.backend.grid.spectral_slices]
        self.fluid.c[...] = c
        self.fluid.time = float(fl["time"])
        self.fluid.step_index = int(fl["step"])
        self.fluid._velocity_valid = False
        self.fluid.forcing.load_state(state.get("forcing", {}))
        self.series.load_state(state["series"])
        self.cfl_warned = bool(state["run"]["cfl_warned"])
        self._load_autocorrelations(state, previous or self.config)
        if self.particles is not None:
            p = state["particles"]
            self.particles.load_state(p)
            for cloud in self.particles:  # a checkpoint holds whole clouds: each rank keeps its own
                self.particles.domain.keep_owned(cloud)
            self._last_particle_sample = int(p["last_sample_step"])
            for cloud in self.particles:
                cloud.recorder.load_state(p[cloud.name])

    def _load_autocorrelations(self, state: dict, previous: SimulationConfig) -> None:
        """The Eulerian autocorrelations of a checkpoint. The flow time scales' one is physics and always
        continues; the output's restarts (logged) when its settings changed since the checkpoint."""
        o, p = self.config.output, previous.output
        same_output = (o.autocorrelation == p.autocorrelation and o.autocorrelation_window == p.autocorrelation_window
                       and o.autocorrelation_points == p.autocorrelation_points)
        ts = self.timescales
        if ts is not None:
            saved = state.get("timescale_autocorrelation", state.get("autocorrelation"))
            if ts.autocorrelation is self.autocorrelation and not same_output:
                ts.autocorrelation = ts.separate_autocorrelation(self.config.numerics.flow_timescales,
                                                                 self.box.points, self.fluid.dt)
            if saved is not None and np.shape(saved["buffer"]) == ts.autocorrelation.buffer.shape:
                ts.autocorrelation.load_state(saved)
            else:  # a checkpoint of a version whose models read the output's autocorrelation, of other settings
                log.warning("resume: the collision models' Eulerian autocorrelation (T_E) restarts: the checkpoint "
                            "holds none of the settings of numerics.flow_timescales")
        if self.autocorrelation is None or (ts is not None and ts.autocorrelation is self.autocorrelation):
            return
        if same_output and "autocorrelation" in state:
            self.autocorrelation.load_state(state["autocorrelation"])
        else:
            log.info("resume: the output's Eulerian autocorrelation (T_E in statistics.nc) restarts: its settings "
                     "changed since the checkpoint")

    def save_checkpoint(self) -> None:
        """Write the checkpoint (:meth:`state`, atomically) to the run directory, then the output files
        (:meth:`flush`); nothing for an in-memory run.
        """
        if not self.write:
            return
        t0 = _time.perf_counter()
        state = self.state()  # collective on MPI ranks: every rank gives its part
        if self.writes:
            save_checkpoint(self.run_dir / CHECKPOINT_NAME, state)
        self._checkpoint_step = self.fluid.step_index
        self.flush()
        self.timers.checkpoint += _time.perf_counter() - t0

    # -------------------------------------------------------------- output
    def attributes(self) -> dict:
        """Global attributes of the output files: title, source (package version), the resolved configuration
        as TOML, CF conventions.
        """
        return {
            "title": f"stocoll statistics: {self.config.name}",
            "source": f"stocoll {__version__}",
            "config_toml": config_to_toml(self.config),
            "Conventions": "CF-1.8",
        }

    def flush(self) -> None:
        """Write the statistics file (atomically) from everything recorded so far (rank 0 of several)."""
        if not self.writes:
            return
        extra = {}
        if self.autocorrelation is not None:
            tau, r = self.autocorrelation.correlation()
            extra["eulerian_autocorrelation"] = (("lag",), r, {"units": "1", "long_name": "R_E(tau)"})
            extra["lag"] = (("lag",), tau, {"units": "s", "long_name": "time lag tau"})
        self.series.write(self.run_dir / STATISTICS_NAME, self.grid.shell_wavenumbers, self.attributes(), extra)
        for cloud in self.particles or []:
            cloud.recorder.write(cloud, self.run_dir, self.attributes(), self.config.fluid.viscosity,
                                 count=self.cloud_counts[cloud.name])

    def _prepare_run_dir(self) -> None:
        d = self.run_dir
        d.mkdir(parents=True, exist_ok=True)
        if not (d / CONFIG_NAME).exists():
            with atomic_write(d / CONFIG_NAME) as tmp:
                tmp.write_text(f"# resolved configuration written by stocoll {__version__}\n"
                               + config_to_toml(self.config))
            write_json(d / "run.json", machine_info())

    def record(self, step: int) -> None:
        """Statistics, spectra and snapshots due at ``step``."""
        o, dt = self.config.output, self.fluid.dt
        t0 = _time.perf_counter()
        if o.statistics.due(step, dt):
            cached_step, cached = self._timescale_values
            shared = self.timescales is not None and self.timescales.autocorrelation is self.autocorrelation
            values = dict(cached) if shared and cached_step == step else self.statistics.compute(self.fluid)
            self.series.append(step, self.fluid.time, values)
        if o.spectra.due(step, dt):
            self.series.append_spectrum(step, self.fluid.time, energy_spectrum(self.fluid))
        if self.particles is not None:
            self._record_particles(step, self.fluid.time)
        t1 = _time.perf_counter()
        self.timers.statistics += t1 - t0
        if self.write and o.snapshots.due(step, dt):
            u = self.fluid.velocity()
            if self.comm.size > 1:
                u = self.backend.gather_physical(u)  # the whole field on rank 0
            if self.writes:
                self.snapshots.velocity(u, self.grid.physical_coordinates(), self.fluid.time, step, self.attributes())
        if self.write and self.particles is not None and o.particle_snapshots.due(step, dt):
            for cloud in self.particles:
                whole = self.particles.domain.gathered(cloud)
                if self.writes:
                    self.snapshots.particles(whole, self.fluid.time, step, self.attributes())
        self.timers.output += _time.perf_counter() - t1

    def _record_particles(self, step: int, time: float) -> None:
        """Particle statistics, autocorrelation samples and PDFs due at ``step`` (``output`` schedules)."""
        o, dt = self.config.output, self.fluid.dt
        if not (o.particle_autocorrelation.due(step, dt) or o.pair_statistics.due(step, dt)
                or o.particle_statistics.due(step, dt)):
            return
        # every cloud whole on rank 0 (on one rank, the clouds themselves); the other ranks only gave theirs
        clouds = [self.particles.domain.gathered(c) for c in self.particles.clouds]
        if not self.comm.is_root:
            return
        if o.particle_autocorrelation.due(step, dt):
            for cloud in clouds:
                cloud.recorder.sample_autocorrelation(cloud)
        if o.pair_statistics.due(step, dt):
            for cloud in clouds:
                cloud.recorder.sample_pairs(cloud, time)
        if not o.particle_statistics.due(step, dt):
            return
        values = [cloud.recorder.compute(cloud) for cloud in clouds]
        # St_t of the statistics: T_L the tracers' Lagrangian integral time, where a tracer cloud exists
        t_l = next((v["tau_fatp_t"] for v, c in zip(values, clouds) if c.mover.tracer), np.nan)
        interval = (step - self._last_particle_sample) * dt
        self._last_particle_sample = step
        for cloud, v in zip(clouds, values):
            cloud.recorder.append(cloud, step, time, v, interval, self.box.length, t_l, self.kernels)
        if time >= o.pdf_start_time:
            for cloud in clouds:
                cloud.recorder.accumulate_pdfs(cloud)

    def _sample_autocorrelations(self, step: int) -> None:
        """Eulerian autocorrelation samples due at ``step``: the output's and the flow time scales' (once if
        they are one)."""
        dt = self.fluid.dt
        t0 = _time.perf_counter()
        ac = self.autocorrelation
        if ac is not None and self.config.output.autocorrelation.due(step, dt):
            ac.sample(self.fluid.velocity(), self.backend)
        ts = self.timescales
        if ts is not None and ts.autocorrelation is not ac and ts.sample_due(step):
            ts.autocorrelation.sample(self.fluid.velocity(), self.backend)
        self.timers.statistics += _time.perf_counter() - t0

    def _update_timescales(self, step: int) -> None:
        """The fluid time scales the collision models use, on ``numerics.flow_timescales.every``."""
        if self.timescales is None or not self.timescales.due(step):
            return
        t0 = _time.perf_counter()
        t_l, taylor, values = self.timescales.compute(self.fluid)
        self._timescale_values = (step, values)
        self.particles.set_flow(t_l, taylor)
        self.timers.statistics += _time.perf_counter() - t0

    def _advance_particles(self) -> None:
        t0 = _time.perf_counter()
        records = self.particles.advance(self.fluid.velocity(), self.fluid.step_index)
        if self.comm.size > 1:  # every rank's collision records to rank 0, whose recorders keep the statistics
            parts = self.comm.gather(records, root=0)
            records = ({name: [r for part in parts for r in part[name]] for name in records}
                       if self.comm.is_root else dict.fromkeys(records, []))
        for cloud in self.particles:
            if records[cloud.name]:
                cloud.recorder.add_collisions(records[cloud.name])
        self.timers.particles += _time.perf_counter() - t0

    def _check_finite(self) -> None:
        fluid = self.fluid
        if not fluid.is_finite():
            raise SimulationDiverged(
                f"the velocity field is not finite at step {fluid.step_index} (t = {fluid.time:.6g} s); "
                f"last CFL = {fluid.cfl:.3g}. Reduce numerics.time_step.")

    # ----------------------------------------------------------------- run
    def run(self, until_step: int | None = None, progress: bool | None = None) -> dict:
        """Run to the stop criterion (or to ``until_step``, as if interrupted there).

        Returns the run summary (also written to ``summary.json``).
        """
        cfg, fluid = self.config, self.fluid
        o, dt = cfg.output, fluid.dt
        end = self.total_steps if until_step is None else min(until_step, self.total_steps)
        if self.writes:
            self._prepare_run_dir()
            log.info("%s", self.summary())
        for w in self.preflight.warnings:
            log.warning("%s", w)
        if fluid.step_index >= end:
            log.info("nothing to do: the run is at step %d of %d", fluid.step_index, end)
            return self.finish(0, 0.0)
        if fluid.step_index == 0:
            self._update_timescales(0)
            self.record(0)
            self._sample_autocorrelations(0)
        self._stop_requested = 0
        bar = _progress_bar(end, fluid.step_index, progress if self.comm.is_root else False)
        # Ctrl-C and SIGTERM stop at the end of a step (only the main thread may install handlers)
        handle = self.write and threading.current_thread() is threading.main_thread()
        previous = {s: signal.getsignal(s) for s in SIGNALS} if handle else {}
        for s in previous:
            signal.signal(s, self._request_stop)
        start_wall, start_step = _time.perf_counter(), fluid.step_index
        last_wall, last_step = start_wall, start_step
        # log lines above the progress bar, not through it
        console = _logging_above(bar)
        try:
            console.__enter__()
            if o.nan_check.interval(dt):
                self._check_finite()  # the state we start from (a resumed or hand-edited one)
            while fluid.step_index < end and not self._stop_requested:
                if self.particles is not None:
                    self._advance_particles()
                t0 = _time.perf_counter()
                if self.particles is not None:
                    fluid.set_particle_force(self.particles.force, self.particles.mean_force)
                fluid.step()
                self.timers.fluid += _time.perf_counter() - t0
                step = fluid.step_index
                self._check_cfl()
                if o.nan_check.due(step, dt):
                    self._check_finite()
                self._sample_autocorrelations(step)
                self._update_timescales(step)
                self.record(step)
                if self.comm.size > 1:  # a signal reaches the ranks at different steps: all stop at the same one
                    self._stop_requested = int(self.comm.allreduce_max(int(self._stop_requested)))
                if bar is not None:
                    bar.update(1)
                if o.progress.due(step, dt):
                    now = _time.perf_counter()
                    rate = (step - last_step) / max(now - last_wall, 1e-12)
                    last_wall, last_step = now, step
                    msg = (f"step {step}/{end}  t = {fluid.time:.5g} s  q_f^2 = {fluid.kinetic_energy():.5g} "
                           f"m^2/s^2  CFL = {fluid.cfl:.3f}  {rate:.1f} steps/s")
                    if bar is not None:
                        bar.set_postfix_str(f"q_f^2={fluid.kinetic_energy():.4g} CFL={fluid.cfl:.2f}")
                    log.info(msg)
                if o.checkpoint.due(step, dt) and step < end:
                    self.save_checkpoint()
            wall = _time.perf_counter() - start_wall
            self.save_checkpoint()
        except OSError as err:
            raise RunError(self._write_failure(err)) from err
        except Exception:
            self._flush_after_failure()
            raise
        finally:
            console.__exit__(None, None, None)
            if bar is not None:
                bar.close()
            for sig, handler in previous.items():
                signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
        if self._stop_requested:
            log.warning("interrupted (%s) at step %d of %d; checkpoint written. Continue with: stocoll run --resume %s",
                        signal.Signals(self._stop_requested).name, fluid.step_index, end, self.run_dir)
        return self.finish(fluid.step_index - start_step, wall)

    @property
    def interrupted(self) -> int:
        """The signal that stopped the last :meth:`run` early, or 0."""
        return int(self._stop_requested)

    def _request_stop(self, signum, frame):
        self._stop_requested = signum

    def _flush_after_failure(self) -> None:
        """Write the statistics computed so far (the run is failing; a write failure here is logged only)."""
        try:
            self.flush()
        except OSError as err:  # pragma: no cover - the disk failed too
            log.error("the statistics since the last checkpoint could not be written: %s", err)

    def _write_failure(self, err: OSError) -> str:
        where = f" {err.filename}" if err.filename else ""
        last = (f"the last checkpoint (step {self._checkpoint_step}) is intact"
                if self._checkpoint_step is not None else "no checkpoint was written yet")
        return (f"writing{where} failed at step {self.fluid.step_index}: {err.strerror or err}. Free space or fix "
                f"the permissions of {self.run_dir}, then continue with: stocoll run --resume {self.run_dir} ({last}; "
                f"statistics after it are lost)")

    def _check_cfl(self) -> None:
        cfl = self.fluid.cfl
        if cfl > self.cfl_abort or not np.isfinite(cfl):
            raise SimulationDiverged(
                f"CFL = {cfl:.3g} at step {self.fluid.step_index} exceeds numerics.cfl_abort = {self.cfl_abort:.3g}: "
                f"the time step {self.fluid.dt:g} s is unstable for this flow; reduce numerics.time_step.")
        if cfl > self.cfl_warn and not self.cfl_warned:
            self.cfl_warned = True
            log.warning("CFL = %.3g at step %d exceeds numerics.cfl_warn = %.3g (the %s linear stability bound "
                        "is %.3g; it assumes the largest |u|+|v|+|w| meets the largest wavenumber in every "
                        "direction, so it is pessimistic). The run continues and stops if CFL passes "
                        "numerics.cfl_abort = %.3g; RK4 (numerics.scheme) allows 1.6 times the step",
                        cfl, self.fluid.step_index, self.cfl_warn, self.fluid.tableau.name, cfl_bound(self.fluid.tableau, self.grid),
                        self.cfl_abort)

    def finish(self, steps: int, wall: float) -> dict:
        """The run summary of :meth:`run_summary` for ``steps`` steps in ``wall`` seconds; written to
        ``summary.json`` and logged, unless the run is in memory.
        """
        summary = self.run_summary(steps, wall)
        if self.comm.size > 1:
            summary = self.comm.bcast(summary)  # rank 0 holds the particle statistics
        if self.writes:
            write_json(self.run_dir / "summary.json", summary)
            log.info("%s", format_summary(summary))
            log.info("output in %s", self.run_dir.resolve())
        return summary

    def run_summary(self, steps: int, wall: float) -> dict:
        """Throughput and time-averaged statistics after ``averages_start_time``."""
        t = np.asarray(self.series.time)
        start = self.config.output.averages_start_time
        sel = t >= start
        averages, fluctuations = {}, {}
        if sel.any():
            for k in self.series.variables:
                col = self.series.column(k)[sel]
                col = col[np.isfinite(col)]
                if col.size and k in RUNNING_ESTIMATES:  # its last value already uses every sample
                    averages[k], fluctuations[k] = float(col[-1]), float("nan")
                elif col.size:
                    averages[k] = float(np.mean(col))
                    fluctuations[k] = float(np.std(col))
        clouds = {}
        if self.particles is not None:
            collision_seconds = self.particles.collision_seconds()
            for cloud in self.particles:
                series = cloud.recorder.series
                ts = np.asarray(series.time)
                m = ts >= start
                a = {k: _finite_mean(series.column(k)[m]) for k in series.variables if k != "tau_fatp_t"}
                if series.time:
                    a["tau_fatp_t"] = float(series.column("tau_fatp_t")[-1])
                a["model"] = collision_label(cloud.collisions)
                a["wall_seconds"] = float(self.particles.seconds[cloud.name])
                if cloud.name in collision_seconds:
                    a["contact_seconds"] = collision_seconds[cloud.name]
                clouds[cloud.name] = a
        return {
            "particles": clouds,
            "interrupted": signal.Signals(self._stop_requested).name if self._stop_requested else None,
            "steps": int(steps),
            "wall_seconds": float(wall),
            "steps_per_second": float(steps / wall) if wall > 0 else None,
            "ms_per_step": float(1e3 * wall / steps) if steps else None,
            "timers": self.timers.as_dict(),
            "final_step": int(self.fluid.step_index),
            "final_time": float(self.fluid.time),
            "averages_from_time": float(start),
            "averaged_samples": int(sel.sum()),
            "averages": averages,
            "std": fluctuations,
            "threads": self.threads,
            "fft": self.backend.describe(),
        }


def _finite_mean(a: np.ndarray) -> float | None:
    a = a[np.isfinite(a)]
    return float(np.mean(a)) if a.size else None


def format_summary(s: dict) -> str:
    state = f"run interrupted ({s['interrupted']})" if s.get("interrupted") else "run finished"
    lines = [f"{state}: {s['steps']} steps in {s['wall_seconds']:.1f} s"
             + (f" ({s['steps_per_second']:.1f} steps/s, {s['ms_per_step']:.1f} ms/step)" if s["steps"] else "")]
    t = s["timers"]
    lines.append("  wall time: " + ", ".join(f"{k} {v:.1f} s" for k, v in t.items()))
    for name, a in s.get("particles", {}).items():
        if a and a.get("q_p2") is not None:
            g = {k: (f"{v:.4g}" if isinstance(v, float) else "n/a") for k, v in a.items()}
            lines.append(f"  particles {name}: q_p^2 = {g['q_p2']}, q_f@p^2 = {g['q_fatp2']}, q_fp = {g['q_fp']} "
                         f"m^2/s^2, R_fp = {g['r_fp']}, tau_fp^F = {g['tau_fp_f']} s, tau_f@p^t = "
                         f"{g.get('tau_fatp_t', 'n/a')} s, St_t = {g['st_t']}; Eq. 49: q_fp/(2 q_f@p^2) = "
                         f"{g['qfp_ratio']} vs eta_r/(1+eta_r) = {g['qfp_ratio_theory']}; Eq. 50: q_p^2 vs "
                         f"q_fp/2 = {g['qp2_theory']}")
    lines += collision_table(s)
    if s["averages"]:
        a, d = s["averages"], s["std"]
        lines.append(f"  averages over t >= {s['averages_from_time']:g} s ({s['averaged_samples']} samples):")
        for k, unit in (("q_f2", "m^2/s^2"), ("re_lambda", ""), ("re_l", ""), ("eulerian_integral_time", "s"),
                        ("tau_eta", "s"), ("eta", "m"), ("eps", "m^2/s^3")):
            if k in a:
                spread = "(final running estimate)" if k in RUNNING_ESTIMATES else f"± {d[k]:.2g}"
                lines.append(f"    {k:24s} {a[k]:.4g} {spread} {unit}")
    return "\n".join(lines)


def collision_label(model) -> str:
    """'none', 'dps', or '<sop|csop>-<lfa|gfa>' for a collision model."""
    if model.stochastic:
        return f"{model.name}-{model.settings.frequency}"
    return model.name


def collision_table(s: dict) -> list[str]:
    """Side-by-side averages of the colliding clouds of a run summary (empty if there are none)."""
    rows = [(name, a) for name, a in s.get("particles", {}).items() if a and a.get("model", "none") != "none"]
    if not rows:
        return []
    cols = (("q_p2", "q_p^2"), ("q_fp", "q_fp"), ("r_fp", "R_fp"), ("collision_frequency", "f_c [1/s]"),
            ("collision_frequency_eq45", "Eq.45 [1/s]"), ("r_pp", "R_pp coll"), ("r_fp_coll", "R_fp coll"),
            ("mean_relative_velocity", "<|w|> [m/s]"), ("mean_collision_angle", "angle [rad]"))
    fmt = lambda v: f"{v:11.4g}" if isinstance(v, float) else f"{'n/a':>11s}"  # noqa: E731
    out = [f"  collisions, averages over t >= {s['averages_from_time']:g} s:",
           "    " + f"{'cloud':14s}{'model':10s}" + "".join(f"{h:>12s}" for _, h in cols)]
    for name, a in rows:
        out.append("    " + f"{name[:13]:14s}{a['model']:10s}" + "".join(" " + fmt(a.get(k)) for k, _ in cols))
    return out


def machine_info() -> dict:
    import numba
    import numpy

    info = {
        "stocoll": __version__,
        "python": sys.version.split()[0],
        "numpy": numpy.__version__,
        "numba": numba.__version__,
        "platform": platform.platform(),
        "processor": _cpu_name(),
        "host": socket.gethostname(),
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }
    try:
        import pyfftw

        info["pyfftw"] = pyfftw.__version__
    except ImportError:  # pragma: no cover
        pass
    return info


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:  # pragma: no cover
        pass
    return platform.processor()


def _logging_above(bar):
    """A context in which the stocoll logger writes above the progress bar ``bar`` (tqdm), if there is one."""
    if bar is None:
        return contextlib.nullcontext()
    from tqdm.contrib.logging import logging_redirect_tqdm

    return logging_redirect_tqdm(loggers=[log])


def _progress_bar(total: int, initial: int, progress: bool | None):
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="step", dynamic_ncols=True, leave=False)
