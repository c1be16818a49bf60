"""The particle phase of a simulation: its clouds, their time stepping and their statistics.

One-way coupled: the clouds read the fluid velocity on the grid and never
act on it, so any number of clouds (the paper's four cases, tracers, and
later one per collision model) share one turbulent flow.

Order of work in :meth:`ParticlePhase.advance` (called before the fluid
step, with the velocity at ``t_n`` frozen): for each cloud,
``particle_substeps`` sub-steps of ``dt_f / particle_substeps`` in one
fused kernel (interpolation, drag, push). Clouds are re-sorted by grid cell
every ``particle_sort_every`` steps.
"""

from __future__ import annotations

import logging
import time as _time
from pathlib import Path

import numpy as np

from ..collisions.dps import Workspace, collide_substep, worst_overlap
from ..collisions.stochastic import STOCHASTIC_VARIABLES, StochasticCollisions
from ..io import TimeSeries
from ..statistics.collisions import (
    COLLISION_VARIABLES,
    OVERLAP_TOLERANCE,
    CollisionStatistics,
)
from ..statistics.particles import PARTICLE_VARIABLES, ParticleStatistics
from . import kernels
from .cloud import DRAG_LAWS, INTEGRATORS, INTERPOLATIONS, ParticleCloud, make_cloud

#: 1/tau_p of a tracer [1/s]: with the exponential integrator the velocity is the fluid's
TRACER_INV_TAU = 1e12


class ParticlePhase:
    """All clouds of a simulation (``config.particles``), with their statistics and output."""

    def __init__(self, config, grid_points: int):
        self.config = config
        self.n = grid_points
        self.length = config.box.length
        self.dt = config.numerics.time_step
        self.substeps = config.numerics.particle_substeps
        out = config.output
        ac = out.particle_autocorrelation
        interval = ac.interval(self.dt)
        lags = int(round(out.particle_autocorrelation_window / (max(interval, 1) * self.dt))) + 1
        self.clouds: list[ParticleCloud] = []
        self.settings: list[tuple[int, int, int]] = []
        self.statistics: list[ParticleStatistics] = []
        self.series: list[TimeSeries] = []
        self.collisions: list[CollisionStatistics | None] = []
        self._last_sample_step = 0
        self._workspaces = {cc.name: Workspace() for cc in config.particles if cc.collisions == "dps"}
        self.stochastic: dict[str, StochasticCollisions] = {}
        #: wall seconds spent advancing each cloud (push and collisions), for the cost of each model
        self.seconds: dict[str, float] = {cc.name: 0.0 for cc in config.particles}
        #: of ``seconds``, the time DPS clouds spend on collisions: finding, resolving and recording contacts
        #: and the fluid seen at the moved particles (the push excluded)
        self.contact_seconds: dict[str, float] = {}
        self.contact_unknown: set[str] = set()
        for cc in config.particles:
            count = cc.particle_count(self.length)
            try:
                cloud = make_cloud(count, self.length, cc.diameter, cc.density, cc.seed, name=cc.name)
            except ValueError as err:
                raise ValueError(f"particles {cc.name!r}: {err}") from None
            cloud.set_fluid(config.fluid.density, config.fluid.viscosity)
            if cc.tracer:
                cloud.inv_tau_stokes[:] = TRACER_INV_TAU
                cloud.re_coef[:] = 0.0
                self.settings.append((INTERPOLATIONS[cc.interpolation], kernels.STOKES, kernels.EXPONENTIAL))
            else:
                self.settings.append((INTERPOLATIONS[cc.interpolation], DRAG_LAWS[cc.drag], INTEGRATORS[cc.integrator]))
            self.clouds.append(cloud)
            self.statistics.append(ParticleStatistics(count, out.particle_autocorrelation_samples, interval, lags,
                                                      self.dt))
            colliding = cc.collisions != "none"
            self.collisions.append(CollisionStatistics(1 if cc.is_stochastic else 2, out.pdf_start_time)
                                   if colliding else None)
            if cc.is_stochastic:
                self.stochastic[cc.name] = StochasticCollisions(cc, cloud, self.length, self.n, self.dt,
                                                                self.substeps, self.settings[-1][1],
                                                                self.collisions[-1])
            self.series.append(TimeSeries({**PARTICLE_VARIABLES, **(COLLISION_VARIABLES if colliding else {}),
                                           **(STOCHASTIC_VARIABLES if cc.is_stochastic else {})}))
            cloud.sort_by_cell(self.n, self.length)

    def __len__(self) -> int:
        return len(self.clouds)

    @property
    def count(self) -> int:
        return sum(c.count for c in self.clouds)

    def initialize(self, velocity: np.ndarray) -> None:
        """Fluid velocity seen at the initial positions; initial particle velocity from the config."""
        for cloud, cc, (scheme, _, _) in zip(self.clouds, self.config.particles, self.settings):
            kernels.interpolate(velocity, cloud.x, self.n / self.length, scheme, cloud.uf)
            cloud.v[...] = cloud.uf if (cc.initial_velocity == "fluid" or cc.tracer) else 0.0
            if cc.name in self.stochastic:
                self.stochastic[cc.name].initialize(cloud)

    def set_flow(self, fluid_values: dict) -> None:
        """Pass the latest fluid statistics to the stochastic models: ``T_L`` (the Eulerian integral time
        ``T_E``, or the large-eddy time ``L_11/u'`` while ``T_E`` is not yet known) and the Taylor time."""
        t_l = fluid_values.get("eulerian_integral_time", np.nan)
        if not (np.isfinite(t_l) and t_l > 0):
            t_l = fluid_values.get("eddy_turnover_time", np.nan)
        for sc in self.stochastic.values():
            sc.set_flow(float(t_l), float(fluid_values.get("taylor_time", np.nan)))

    def advance(self, velocity: np.ndarray, step: int) -> None:
        """Advance every cloud over one fluid step on the frozen ``velocity`` (3, N, N, N)."""
        dtp = self.dt / self.substeps
        inv_dx = self.n / self.length
        sort = self.config.numerics.particle_sort_every
        for cloud, cc, cs, (scheme, law, integ) in zip(self.clouds, self.config.particles, self.collisions,
                                                       self.settings):
            t0 = _time.perf_counter()
            if cc.name in self.stochastic:
                self.stochastic[cc.name].advance(cloud, velocity, inv_dx, scheme, integ, step, step * self.dt)
            elif cs is None:
                kernels.advance(cloud.x, cloud.v, cloud.uf, velocity, inv_dx, self.length, cloud.inv_tau_stokes,
                                cloud.re_coef, dtp, self.substeps, scheme, law, integ)
            else:
                self._advance_colliding(cloud, cc, cs, velocity, dtp, scheme, law, integ, step * self.dt)
            if cc.tracer:  # a tracer's velocity is the fluid's where it is now, not one sub-step ago
                cloud.v[...] = cloud.uf
            if sort and (step + 1) % sort == 0:
                cloud.sort_by_cell(self.n, self.length)
            self.seconds[cc.name] += _time.perf_counter() - t0

    def _advance_colliding(self, cloud, cc, cs, velocity, dtp, scheme, law, integ, time) -> None:
        """Sub-steps with deterministic collisions (DPS): push, then find and resolve every contact."""
        inv_dx = self.n / self.length
        for _ in range(self.substeps):
            ws = self._workspaces[cloud.name].ensure(cloud.count)
            x0 = ws.x0
            np.copyto(x0, cloud.x)  # no allocation per sub-step
            kernels.advance(cloud.x, cloud.v, cloud.uf, velocity, inv_dx, self.length, cloud.inv_tau_stokes,
                            cloud.re_coef, dtp, 1, scheme, law, integ)
            t0 = _time.perf_counter()
            rec = collide_substep(x0, cloud.x, cloud.v, cloud.diameter, self.length, dtp, cc.restitution,
                                  workspace=ws)
            if rec["collisions"]:
                cs.add(rec, cloud.uf, time)  # the fluid seen at the end of the push, before the collided move
                moved = np.unique(np.concatenate([rec["p"], rec["q"]]))
                kernels.interpolate_subset(velocity, cloud.x, moved, inv_dx, scheme, cloud.uf)
            self.contact_seconds[cloud.name] = self.contact_seconds.get(cloud.name, 0.0) + _time.perf_counter() - t0

    def record(self, step: int, time: float) -> None:
        """Statistics, autocorrelation samples and PDFs due at ``step``."""
        o = self.config.output
        if o.particle_autocorrelation.due(step, self.dt):
            for cloud, st in zip(self.clouds, self.statistics):
                if st.autocorrelation is not None:
                    st.sample_autocorrelation(cloud)
        if not o.particle_statistics.due(step, self.dt):
            return
        values = [st.compute(cloud, law, cc.tracer) for cloud, st, cc, (_, law, _) in
                  zip(self.clouds, self.statistics, self.config.particles, self.settings)]
        tl = next((v["tau_fatp_t"] for v, cc in zip(values, self.config.particles) if cc.tracer), np.nan)
        interval = (step - self._last_sample_step) * self.dt
        self._last_sample_step = step
        for v, series, cloud, cs in zip(values, self.series, self.clouds, self.collisions):
            v["st_t"] = v["tau_fp_f"] / tl if np.isfinite(tl) and tl > 0 else np.nan
            if cloud.name in self.stochastic:
                v.update(self.stochastic[cloud.name].inputs)
            if cs is not None:
                v.update(cs.compute(cloud.count, interval, self.length**3, cloud.diameter, v["q_p2"], v["r_fp"],
                                    v["q_fatp2"], v["eta_r"]))
            if cloud.name in self._workspaces:
                v["max_overlap"] = worst_overlap(cloud.x, cloud.diameter, self.length)
                if v["max_overlap"] > OVERLAP_TOLERANCE:
                    logging.getLogger("stocoll").warning(
                        "cloud %s: spheres overlap by %.3g d_p at step %d (tolerance %.0e d_p)", cloud.name,
                        v["max_overlap"], step, OVERLAP_TOLERANCE)
            series.append(step, time, v)
        if time >= o.pdf_start_time:
            for cloud, st in zip(self.clouds, self.statistics):
                st.accumulate_pdfs(cloud)

    def write(self, run_dir: Path, attrs: dict) -> None:
        for cloud, cc, st, series, cs in zip(self.clouds, self.config.particles, self.statistics, self.series,
                                             self.collisions):
            a = {**attrs, "cloud": cc.name, "particles": cloud.count, "diameter_m": cloud.diameter,
                 "density_kg_m3": cloud.density, "tracer": int(cc.tracer),
                 "stokes_response_time_s": cloud.stokes_time(self.config.fluid.viscosity) if not cc.tracer else 0.0}
            extra = st.pdf_variables()
            if cs is not None:
                extra.update(cs.pdf_variables())
                a["collisions"] = cc.collisions
                a["restitution"] = cc.restitution
                if cc.is_stochastic:
                    a.update({f"stochastic_{k}": (v if not isinstance(v, bool) else int(v))
                              for k, v in cc.stochastic.model_dump().items() if v is not None})
            series.write(run_dir / f"particles_{cc.name}.nc", None, a, extra)

    def state(self) -> dict:
        d = {"last_sample_step": self._last_sample_step, "seconds": dict(self.seconds),
             "contact_seconds": dict(self.contact_seconds)}
        for cloud, st, series, cs in zip(self.clouds, self.statistics, self.series, self.collisions):
            d[cloud.name] = {"x": cloud.x, "v": cloud.v, "uf": cloud.uf, "ids": cloud.ids,
                             "inv_tau_stokes": cloud.inv_tau_stokes, "re_coef": cloud.re_coef,
                             "statistics": st.state(), "series": series.state()}
            if cs is not None:
                d[cloud.name]["collisions"] = cs.state()
            if cloud.name in self.stochastic:
                d[cloud.name]["stochastic"] = self.stochastic[cloud.name].state()
        return d

    def load_state(self, d: dict) -> None:
        self._last_sample_step = int(d["last_sample_step"])
        self.seconds.update({k: float(v) for k, v in d.get("seconds", {}).items()})
        saved = {k: float(v) for k, v in d.get("contact_seconds", {}).items()}
        self.contact_seconds.update(saved)
        # a checkpoint written before contact times were kept: this DPS cloud's share is not known
        self.contact_unknown = {n for n in self._workspaces if n not in saved and self.seconds.get(n, 0.0) > 0}
        for cloud, st, series, cs in zip(self.clouds, self.statistics, self.series, self.collisions):
            c = d[cloud.name]
            if cs is not None:
                cs.load_state(c["collisions"])
            if cloud.name in self.stochastic:
                self.stochastic[cloud.name].load_state(c["stochastic"])
            cloud.x, cloud.v, cloud.uf = (np.ascontiguousarray(c[k]) for k in ("x", "v", "uf"))
            cloud.ids = np.asarray(c["ids"])
            cloud.inv_tau_stokes = np.asarray(c["inv_tau_stokes"], dtype=float)
            cloud.re_coef = np.asarray(c["re_coef"], dtype=float)
            st.load_state(c["statistics"])
            series.load_state(c["series"])
