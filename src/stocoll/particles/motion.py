"""How a particle moves: drag laws, interpolations of the fluid velocity, integrators, and the mover.

Equation of motion (paper Eqs. 6–10): ``dx/dt = v``, ``dv/dt = (u_f - v) / tau_p``
with ``tau_p = tau_St / f_D(Re_p)``, ``tau_St = rho_p d_p^2 / (18 mu_f)`` and
``Re_p = rho_f d_p |u_f - v| / mu_f``. Each choice is a registered component
(:data:`DRAG_LAWS`, :data:`INTERPOLATIONS`, :data:`INTEGRATORS`) that names
the code of its branch in the kernels of :mod:`stocoll.particles.kernels`;
:class:`Mover` holds one of each.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..registry import Registry
from . import kernels

DRAG_LAWS = Registry("drag law", "particles.drag")
INTERPOLATIONS = Registry("interpolation", "particles.interpolation")
INTEGRATORS = Registry("integrator", "particles.integrator")

#: 1/tau_p of a tracer [1/s]: with the exponential integrator the velocity is the fluid's
TRACER_INV_TAU = 1e12


def stokes_time(density: float, diameter: float, viscosity: float) -> float:
    """Stokes response time ``tau_St = rho_p d_p^2 / (18 mu_f)`` [s] (``f_D = 1``); inf for ``mu_f = 0``."""
    return density * diameter**2 / (18.0 * viscosity) if viscosity > 0 else math.inf


def inverse_stokes_time(density: float, diameter: float, viscosity: float) -> float:
    """``1 / tau_St = 18 mu_f / (rho_p d_p^2)`` [1/s], the form the kernels use."""
    return 18.0 * viscosity / (density * diameter**2)


def particle_number(volume_fraction: float, box_length: float, diameter: float) -> float:
    """``N = alpha_p L^3 / (pi d_p^3 / 6)``, the (real) number of spheres of a volume fraction."""
    return volume_fraction * box_length**3 / (math.pi * diameter**3 / 6.0)


def particle_count(volume_fraction: float, box_length: float, diameter: float) -> int:
    """``particle_number`` (``N = alpha_p L^3 / (pi d_p^3 / 6)`` of a volume fraction) rounded to an integer."""
    return int(round(particle_number(volume_fraction, box_length, diameter)))


def volume_fraction(count: float, box_length: float, diameter: float) -> float:
    """``alpha_p = N (pi d_p^3 / 6) / L^3``, the inverse of :func:`particle_count`."""
    return count * math.pi * diameter**3 / 6.0 / box_length**3


@DRAG_LAWS.register("stokes")
class StokesDrag:
    """``f_D = 1``: Stokes drag."""

    code = kernels.STOKES

    @staticmethod
    def factor(re_p: np.ndarray) -> np.ndarray:
        return np.ones_like(re_p)


@DRAG_LAWS.register("schiller_naumann")
class SchillerNaumann:
    """``f_D = 1 + 0.15 Re_p^0.687`` (paper Eq. 10; Schiller & Naumann 1933)."""

    code = kernels.SCHILLER_NAUMANN

    @staticmethod
    def factor(re_p: np.ndarray) -> np.ndarray:
        return 1.0 + kernels.schiller_naumann_correction(re_p)


@INTERPOLATIONS.register("trilinear")
class Trilinear:
    """Trilinear interpolation of the grid velocity (second order, 2x2x2 points)."""

    code = kernels.TRILINEAR
    stencil = 2


@INTERPOLATIONS.register("tricubic")
class Tricubic:
    """Tricubic Lagrange interpolation (third order, 4x4x4 points; the paper's DPS)."""

    code = kernels.TRICUBIC
    stencil = 4


@INTEGRATORS.register("verlet")
class Verlet:
    """Velocity Verlet with the drag at the new position implicit in ``v'`` (the paper's)."""

    code = kernels.VERLET


@INTEGRATORS.register("exponential")
class Exponential:
    """Exact for a frozen fluid velocity and ``tau_p`` over the sub-step."""

    code = kernels.EXPONENTIAL


@dataclass(frozen=True)
class Mover:
    """How a cloud's particles move: a drag law, an interpolation and an integrator, by registered name.

    ``tracer``: the particles follow the fluid (``tau_p -> 0``): Stokes drag with
    ``1/tau_p`` = ``TRACER_INV_TAU`` (1e12 1/s) and the exponential integrator, whatever
    ``drag`` and ``integrator`` say, and the velocity set to the fluid's after each step.
    """

    drag: str = "schiller_naumann"
    interpolation: str = "tricubic"
    integrator: str = "verlet"
    tracer: bool = False

    def __post_init__(self):
        for registry, name in ((DRAG_LAWS, self.drag), (INTERPOLATIONS, self.interpolation),
                               (INTEGRATORS, self.integrator)):
            registry.resolve(name)

    @property
    def drag_law(self):
        """The drag-law component in use (Stokes drag for tracers, whatever ``drag`` says)."""
        return DRAG_LAWS[self.drag if not self.tracer else "stokes"]

    @property
    def codes(self) -> tuple[int, int, int]:
        """Kernel codes ``(interpolation, drag law, integrator)``."""
        integrator = "exponential" if self.tracer else self.integrator
        return INTERPOLATIONS[self.interpolation].code, self.drag_law.code, INTEGRATORS[integrator].code

    def describe(self) -> str:
        """One-line description: drag law, interpolation and integrator (``tracers`` and the interpolation for
        tracers).
        """
        if self.tracer:
            return f"tracers, {self.interpolation}"
        return f"{self.drag}, {self.interpolation}, {self.integrator}"

    def coefficients(self, count: int, density: float, diameter, fluid_density: float,
                     fluid_viscosity: float) -> tuple[np.ndarray, np.ndarray]:
        """Per-particle kernel coefficients ``(1/tau_St [1/s], rho_f d_p / mu_f [s/m])``, each (count,);
        ``diameter`` [m] one for all, or each particle's (count,)."""
        if self.tracer:
            return np.full(count, TRACER_INV_TAU), np.zeros(count)
        d = np.asarray(diameter, dtype=np.float64)
        inv_tau = inverse_stokes_time(density, d, fluid_viscosity)
        re_coef = fluid_density * d / fluid_viscosity if fluid_viscosity > 0 else np.zeros_like(d)
        return (np.broadcast_to(inv_tau, (count,)).astype(np.float64, copy=True),
                np.broadcast_to(re_coef, (count,)).astype(np.float64, copy=True))

    def advance(self, cloud, ctx, substeps: int | None = None) -> None:
        """``substeps`` (default: the step's ``ctx.substeps``) sub-steps of ``ctx.dt`` [s] of every particle on
        the frozen ``ctx.velocity`` (a :class:`~stocoll.particles.cloud.StepContext`), with the cloud's body
        acceleration; a two-way cloud's drag impulse accumulates in ``cloud.impulse``."""
        interpolation, law, integrator = self.codes
        ctx.kernels.advance(cloud.x, cloud.v, cloud.uf, ctx.points, ctx.frame, ctx.inv_dx, ctx.length,
                            cloud.inv_tau_stokes, cloud.re_coef, ctx.dt, ctx.substeps if substeps is None else substeps,
                            interpolation, law, integrator, cloud.gravity, cloud.impulse)

    def end_step(self, cloud) -> None:
        """After a fluid step: a tracer's velocity is the fluid's where it is now, not one sub-step ago."""
        if self.tracer:
            cloud.v[...] = cloud.uf
