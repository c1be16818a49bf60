"""Quantities derived from a configuration before any run (for ``stocoll check``)."""

from __future__ import annotations

import numpy as np

from .config import SimulationConfig
from .fluid import SCHEMES, cfl_bound
from .grid import PeriodicBox, SpectralGrid
from .particles import BYTES_PER_PARTICLE, stokes_time, volume_fraction


def derived_quantities(cfg: SimulationConfig) -> list[str]:
    """Lines of derived quantities of ``cfg`` (grid, forcing band, CFL estimates, particles, memory)."""
    box = PeriodicBox(cfg.box.length, cfg.numerics.grid_points)
    grid = SpectralGrid(box)
    nu = cfg.fluid.kinematic_viscosity
    dt = cfg.numerics.time_step
    lines = ["# derived quantities"]
    lines.append(f"kinematic viscosity nu        {nu:.4g} m^2/s")
    lines.append(f"grid spacing dx (filter width) {box.spacing:.4g} m")
    lines.append(f"fundamental wavenumber kappa0 {box.kappa0:.4g} 1/m")
    lines.append(f"largest resolved wavenumber    {grid.kmax_dealiased:.4g} 1/m (2/3 rule, |n| <= {grid.dealias_cutoff})")
    if cfg.forcing.scheme == "triggered":
        k = grid.kmag
        band = (k >= cfg.forcing.kappa_min) & (k <= cfg.forcing.kappa_max) & (grid.dealias_mask > 0)
        lines.append(f"triggered band                 {cfg.forcing.kappa_min:g}..{cfg.forcing.kappa_max:g} 1/m = "
                     f"{cfg.forcing.kappa_min / box.kappa0:.2f}..{cfg.forcing.kappa_max / box.kappa0:.2f} kappa0, "
                     f"{int(band.sum())} modes in the half layout")
        if int(band.sum()) == 0:
            lines.append("  WARNING: no resolved mode in the band; the run will refuse to start")
    if cfg.forcing.scheme != "none":
        q = cfg.forcing.target_energy
        urms = np.sqrt(2 * q / 3)
        lines.append(f"target rms velocity u'         {urms:.4g} m/s")
        # max(|u|+|v|+|w|) is about 7.7 u' in the paper's forced flow (hit preset, 64^3)
        lines.append(f"CFL estimate (max|u|+|v|+|w| ~ 8 u') {dt * 8 * urms / box.spacing:.3g}")
    bound = cfl_bound(SCHEMES[cfg.numerics.scheme], grid)
    lines.append(f"CFL linear stability bound     {bound:.3g} ({cfg.numerics.scheme})")
    lines.append(f"viscous factor nu kmax^2 dt    {nu * 3 * grid.kmax_dealiased**2 * dt:.3g} (integrated exactly)")
    for cc in cfg.particles:
        n_p = cc.particle_count(cfg.box.length)
        alpha = volume_fraction(n_p, cfg.box.length, cc.diameter)
        if cc.tracer:
            lines.append(f"particles {cc.name:12s} {n_p} tracers")
        else:
            tau = stokes_time(cc.density, cc.diameter, cfg.fluid.viscosity)
            lines.append(f"particles {cc.name:12s} {n_p} (volume fraction {alpha:.4f}), Stokes tau_p {tau:.4g} s "
                         f"= {tau / dt:.3g} dt_f, {cc.drag}, {cc.interpolation}, {cc.integrator}, "
                         f"collisions {cc.collisions}" + (f" (e_c = {cc.restitution:g})" if cc.collisions != "none" else "")
                         + "; "
                         f"{n_p * BYTES_PER_PARTICLE / 2**20:.0f} MiB")
    if cfg.particles:
        lines.append(f"particle sub-step dt_p                {dt / cfg.numerics.particle_substeps:.4g} s "
                     f"({cfg.numerics.particle_substeps} per fluid step)")
    steps = cfg.total_steps
    lines.append(f"steps                          {steps} (t_end = {steps * dt:g} s)")
    n = cfg.numerics.grid_points
    fields = 3 + 5 + 1 + 3 * (4 if cfg.numerics.scheme == "RK4" else 3) + 3 + 3  # spectral
    mem = (fields * n * n * (n // 2 + 1) * 16 + 8 * n**3 * 8) / 2**20
    lines.append(f"fluid memory (work arrays)     {mem:.0f} MiB")
    return lines
