"""What is recorded of a cloud: its statistics, collision statistics and time series, and their output file.

A :class:`CloudRecorder` is attached to a :class:`~stocoll.particles.cloud.ParticleCloud`
as its ``recorder`` by the simulation; the physics never reads it. Per cloud:
:class:`~stocoll.statistics.particles.ParticleStatistics` (moments, PDFs, the
Lagrangian autocorrelation of the fluid seen), the collision statistics when
the cloud's collision model records collisions (``participants > 0``), and
the values the collision model reports each step (its ``output_variables``),
all in one :class:`~stocoll.io.TimeSeries` written to ``particles_<name>.nc``.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ..io import TimeSeries
from .classes import SizeClassStatistics
from .collisions import COLLISION_VARIABLES, OVERLAP_TOLERANCE, CollisionStatistics
from .pairs import PAIR_VARIABLES, PairStatistics
from .particles import PARTICLE_VARIABLES, ParticleStatistics

log = logging.getLogger("stocoll")


class CloudRecorder:
    """Statistics and output of one cloud.

    ``cloud`` the cloud; ``output`` the output settings
    (:class:`~stocoll.config.schema.OutputConfig`); ``dt`` the fluid time step [s]; ``length`` the box side [m];
    ``count`` the cloud's particles over all MPI ranks (default: ``cloud.count``).
    """

    def __init__(self, cloud, output, dt: float, length: float, count: int | None = None):
        ac = output.particle_autocorrelation
        interval = ac.interval(dt)
        lags = int(round(output.particle_autocorrelation_window / (max(interval, 1) * dt))) + 1
        self.statistics = ParticleStatistics(cloud.count if count is None else count,
                                             output.particle_autocorrelation_samples, interval, lags, dt)
        model = cloud.collisions
        self.collisions = (CollisionStatistics(model.participants, output.pdf_start_time)
                           if model.participants else None)
        # g(r) and the kinetic kernel are of one diameter: a polydisperse cloud has its collisions per pair of
        # size classes instead
        self.pairs = (PairStatistics(cloud.diameter, length, output.pair_reference_particles, output.pdf_start_time)
                      if output.pair_statistics.interval(dt) and not cloud.mover.tracer and not cloud.polydisperse
                      else None)
        self.classes = SizeClassStatistics(cloud.sizes, model.participants) if cloud.polydisperse else None
        self.series = TimeSeries({**PARTICLE_VARIABLES, **(COLLISION_VARIABLES if self.collisions else {}),
                                  **(PAIR_VARIABLES if self.pairs else {}), **model.output_variables,
                                  **(self.classes.variables() if self.classes else {})})

    def add_collisions(self, records) -> None:
        """Hand a step's :class:`~stocoll.collisions.CollisionRecords` to the collision statistics, in order."""
        for r in records:
            self.collisions.add_records(r.v1, r.v2, r.k, r.f1, r.f2, r.count, r.time, r.ghosts, r.factors)
        if self.classes is not None:
            self.classes.add_records(records)

    def sample_pairs(self, cloud, time: float) -> None:
        """A sample of the pair statistics (``output.pair_statistics``), if the cloud keeps them."""
        if self.pairs is not None:
            self.pairs.sample(cloud, time)

    def compute(self, cloud) -> dict[str, float]:
        return self.statistics.compute(cloud)

    def append(self, cloud, step: int, time: float, values: dict, interval: float, length: float,
               lagrangian_time: float, kernels) -> None:
        """Complete ``values`` (from :meth:`compute`) with ``St_t`` (``tau_fp^F / T_L``, ``lagrangian_time`` the
        tracers' ``T_L`` [s]), the collision model's inputs and the collision statistics over the last
        ``interval`` [s], and append them to the time series."""
        v = values
        tl = lagrangian_time
        v["st_t"] = v["tau_fp_f"] / tl if np.isfinite(tl) and tl > 0 else np.nan
        v.update(cloud.collisions.inputs())
        if self.pairs is not None:
            v.update(self.pairs.compute(cloud.count))
        if self.collisions is not None:
            # Eq. 45 of a polydisperse cloud with its mean cross-section (per pair of classes in self.classes)
            d = cloud.size_distribution.collision_diameter()
            v.update(self.collisions.compute(cloud.count, interval, length**3, d, v["q_p2"], v["r_fp"],
                                             v["q_fatp2"], v["eta_r"]))
            if self.pairs is not None:
                v["collision_frequency_eq45_g"] = v["collision_frequency_eq45"] * v["g_contact"]
        if self.classes is not None:
            v.update(self.classes.compute(cloud, interval, length**3))
        if getattr(cloud.collisions, "hard_spheres", False):
            v["max_overlap"] = kernels.worst_overlap(cloud.x, cloud.diameters() if cloud.polydisperse
                                                     else cloud.diameter, length)
            if v["max_overlap"] > OVERLAP_TOLERANCE:
                log.warning("cloud %s: spheres overlap by %.3g d_p at step %d (tolerance %.0e d_p)", cloud.name,
                            v["max_overlap"], step, OVERLAP_TOLERANCE)
        self.series.append(step, time, v)

    def sample_autocorrelation(self, cloud) -> None:
        if self.statistics.autocorrelation is not None:
            self.statistics.sample_autocorrelation(cloud)

    def accumulate_pdfs(self, cloud) -> None:
        self.statistics.accumulate_pdfs(cloud)

    def write(self, cloud, run_dir: Path, attrs: dict, fluid_viscosity: float, count: int | None = None) -> None:
        """``particles_<name>.nc`` with the time series, PDFs and the cloud's description in the attributes
        (``count``: the cloud's particles over all MPI ranks, where they are spread over several)."""
        a = {**attrs, "cloud": cloud.name, "particles": cloud.count if count is None else int(count), "diameter_m": cloud.diameter,
             "density_kg_m3": cloud.density, "tracer": int(cloud.mover.tracer),
             "stokes_response_time_s": cloud.stokes_time(fluid_viscosity)}
        if cloud.polydisperse:  # diameter_m and the Stokes time are the largest class's
            a["size_class_diameters_m"] = np.asarray(cloud.sizes.diameters)
            a["size_class_fractions"] = np.asarray(cloud.sizes.fractions)
        extra = self.statistics.pdf_variables()
        if self.pairs is not None:
            extra.update(self.pairs.pdf_variables())
        if self.collisions is not None:
            extra.update(self.collisions.pdf_variables())
            a["collisions"] = cloud.collisions.name
            a.update(cloud.collisions.attributes())
        self.series.write(run_dir / f"particles_{cloud.name}.nc", None, a, extra)

    def state(self) -> dict:
        d = {"statistics": self.statistics.state(), "series": self.series.state()}
        if self.collisions is not None:
            d["collisions"] = self.collisions.state()
        if self.pairs is not None:
            d["pairs"] = self.pairs.state()
        if self.classes is not None:
            d["classes"] = self.classes.state()
        return d

    def load_state(self, d: dict) -> None:
        if self.collisions is not None:
            self.collisions.load_state(d["collisions"])
        self.statistics.load_state(d["statistics"])
        self.series.load_state(d["series"])
        if self.pairs is not None:
            self.pairs.load_state(d.get("pairs", {}))
        if self.classes is not None:
            self.classes.load_state(d["classes"])
