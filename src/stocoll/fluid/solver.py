"""Pseudo-spectral LES of incompressible flow in a periodic cube.

Equations (paper Eqs. 1–5, kinematic form, ``nu = mu_f / rho_f``):

    div u = 0,
    du/dt = -div(u u) - grad(p)/rho_f + div(2 (nu + nu_sgs) S) + f.

In Fourier space, with the projection ``P(k) = I - k k^T / k^2`` that removes
the pressure,

    dc/dt = -nu k^2 c + N(c) + f,     N(c) = P(k) [-i k . T^(k)],
    T_ij = u_i u_j - 2 nu_sgs S_ij   (products in physical space, 2/3 dealiased).

Molecular viscosity is integrated exactly by an integrating factor; the rest
by an explicit Runge–Kutta scheme (:mod:`.timestepping`). The divergence
(conservative) form costs 3 inverse and 6 forward transforms per stage (plus
6 inverse for the strain with Smagorinsky); with exact 2/3 dealiasing the
discrete nonlinear term conserves energy to round-off.

Order of work in :meth:`FluidSolver.step`:

1. ``forcing.begin_step`` with the coefficients at ``t_n``;
2. for each stage: velocity (and strain) to physical space, flux ``T``,
   forward transform, projected divergence, forcing; the stage value from the
   integrating-factor combination;
3. the new coefficients, ``t += dt``, ``step += 1``; the cached physical
   velocity is invalidated.
"""

from __future__ import annotations

import numpy as np

from ..backend import SerialBackend
from ..grid import SpectralGrid
from . import kernels
from .timestepping import SCHEMES, ButcherTableau, IntegratingFactorRK


class SimulationDiverged(RuntimeError):
    """The fluid state is no longer finite or the CFL number exceeded its limit."""


class FluidSolver:
    """State and right-hand side of the spectral LES.

    Parameters
    ----------
    grid : SpectralGrid
    backend : SerialBackend
        Transforms and reductions.
    viscosity : float
        Kinematic viscosity ``nu = mu_f / rho_f`` [m^2/s], >= 0.
    sgs : Smagorinsky or NoSGS
    forcing : forcing component (see :mod:`.forcing`)
    scheme : str or ButcherTableau
        ``"RK3"`` (default) or ``"RK4"``.
    dt : float
        Fixed time step [s].

    Attributes
    ----------
    c : ndarray, (3, N, N, N//2+1) complex
        Fourier coefficients of the velocity [m/s], kept divergence-free and dealiased.
    time : float  [s]
    step_index : int
    cfl : float
        ``dt max(|u|+|v|+|w|) / dx`` at the start of the last step.
    """

    def __init__(self, grid: SpectralGrid, backend: SerialBackend, viscosity: float, sgs, forcing,
                 scheme: str | ButcherTableau = "RK3", dt: float = 1e-3):
        self.grid = grid
        self.backend = backend
        self.viscosity = float(viscosity)
        self.sgs = sgs
        self.forcing = forcing
        self.tableau = SCHEMES[scheme] if isinstance(scheme, str) else scheme
        self.dt = float(dt)
        self.with_strain = sgs.cdelta2 is not None
        self.cdelta2 = float(sgs.cdelta2 or 0.0)
        kx, ky, kz = grid.wavevector
        self.kx, self.ky, self.kz = kx, ky, kz
        self.mask = grid.dealias_mask
        self.inv_k2 = grid.inverse_k2
        self.weight1d = grid.weight.ravel().copy()
        self.scale = 1.0 / grid.n**3
        self.integrator = IntegratingFactorRK(self.tableau, grid.k2, self.viscosity, self.dt)

        b = backend
        s = self.tableau.stages
        self.c = b.zeros_spectral(3)
        self.time = 0.0
        self.step_index = 0
        self.cfl = 0.0
        # work arrays: one scratch for inverse transforms, 5 spectral (flux), 8 physical
        # (u, S, overwritten by the flux), stage rates
        self._scratch = b.empty_spectral()
        self._spec = b.empty_spectral(5)
        self._phys = b.empty_physical(8)
        self._rates = b.zeros_spectral(s, 3)
        self._stage = b.zeros_spectral(3)
        self._planes = np.empty(grid.n)
        self._velocity_valid = False
        forcing.prepare(self)

    # --------------------------------------------------------------- state
    def set_state(self, c: np.ndarray, time: float = 0.0, step_index: int = 0) -> None:
        """Set the velocity coefficients (projected and dealiased here)."""
        self.c[...] = c
        self.project(self.c)
        self.time = float(time)
        self.step_index = int(step_index)
        self._velocity_valid = False

    def project(self, c: np.ndarray) -> None:
        """In place: remove the divergence and everything outside the dealiasing mask."""
        self.grid.project(c)
        c *= self.mask
        self.grid.enforce_hermitian(c)

    # ------------------------------------------------------------ physics
    def velocity(self) -> np.ndarray:
        """Fluid velocity on the grid in physical space [m/s], shape (3, N, N, N).

        The returned array is the solver's own buffer: read it, do not keep it
        across a step. It is computed once per step (3 inverse transforms) and
        reused by the first stage of the next step.
        """
        if not self._velocity_valid:
            for m in range(3):
                kernels.spectral_input(self.c, self.kx, self.ky, self.kz, m, self._scratch)
                self.backend.inverse(self._scratch, self._phys[m])
            self._velocity_valid = True
        return self._phys[:3]

    def rhs(self, c: np.ndarray, out: np.ndarray, reuse_velocity: bool = False) -> None:
        """Non-stiff right-hand side ``N(c) + f`` into ``out`` (3, N, N, Nh).

        With ``reuse_velocity`` the physical velocity already in the buffer
        (from :meth:`velocity`, for these same ``c``) is used as it is.
        Transforms: 3 + 5 inverse (velocity, strain) and 5 forward (flux);
        each inverse goes through one cache-resident scratch array.
        """
        spec, phys, b = self._spec, self._phys, self.backend
        scratch = self._scratch
        for m in range(8 if self.with_strain else 3):
            if m < 3 and reuse_velocity:
                continue
            kernels.spectral_input(c, self.kx, self.ky, self.kz, m, scratch)
            b.inverse(scratch, phys[m])
        kernels.momentum_flux(phys[:3], phys[3:8], self.cdelta2, phys[3:8], self.with_strain)
        b.forward(phys[3:8], spec)
        kernels.projected_divergence(spec, self.kx, self.ky, self.kz, self.inv_k2, self.mask,
                                     self.scale, out)
        self.forcing.add(self, c, out)

    def nonlinear_term(self, c: np.ndarray) -> np.ndarray:
        """``N(c)`` alone (no forcing), as a new array; for tests and diagnostics."""
        out = self.backend.zeros_spectral(3)
        forcing, self.forcing = self.forcing, _Unforced
        try:
            self.rhs(c, out)
        finally:
            self.forcing = forcing
        self._velocity_valid = False
        return out

    def step(self) -> None:
        """Advance one time step ``dt`` (see the module docstring for the order of work)."""
        c0 = self.c
        u = self.velocity()
        kernels.plane_max_abs_sum(u, self._planes)
        self.cfl = self.dt * self.backend.global_max(self._planes) / self.grid.box.spacing
        self.forcing.begin_step(self, c0, self.dt)
        sf = self.integrator.stage_factors
        s = self.tableau.stages
        for i in range(s):
            if i == 0:
                self.rhs(c0, self._rates[0], reuse_velocity=True)
            else:
                f0, factors, coefs, n = sf[i]
                kernels.stage_combination(c0, f0, self._rates, factors, coefs, n, self._stage)
                self.rhs(self._stage, self._rates[i])
        f0, factors, coefs, n = sf[s]
        kernels.stage_combination(c0, f0, self._rates, factors, coefs, n, self._stage)
        self.c, self._stage = self._stage, self.c
        self.time += self.dt
        self.step_index += 1
        self._velocity_valid = False

    # ------------------------------------------------------- diagnostics
    def kinetic_energy(self, c: np.ndarray | None = None) -> float:
        """Resolved kinetic energy ``q_f^2 = <u.u>/2`` [m^2/s^2] (Parseval)."""
        c = self.c if c is None else c
        kernels.plane_weighted_dot(c, c, self.weight1d, self._planes)
        return 0.5 * self.backend.global_sum(self._planes)

    def dot(self, a: np.ndarray, b: np.ndarray) -> float:
        """``<a . b>`` in physical space of two spectral fields (Parseval)."""
        kernels.plane_weighted_dot(a, b, self.weight1d, self._planes)
        return self.backend.global_sum(self._planes)

    def resolved_dissipation(self, c: np.ndarray | None = None) -> float:
        """``eps_res = 2 nu <S:S> = nu <|grad u|^2>`` [m^2/s^3] (incompressible, periodic)."""
        c = self.c if c is None else c
        kernels.plane_weighted_k2_energy(c, self.grid.k2, self.weight1d, self._planes)
        return self.viscosity * self.backend.global_sum(self._planes)

    def energy_rate(self, c: np.ndarray, rate: np.ndarray) -> float:
        """``dq/dt`` of the unforced equations for coefficients ``c`` and non-stiff rate ``rate``."""
        return self.dot(c, rate) - self.resolved_dissipation(c)

    def strain_physical(self) -> np.ndarray:
        """Resolved strain rate [1/s] on the grid, (6, N, N, N), order (11, 22, 33, 12, 13, 23).

        A new array; the cached velocity is kept.
        """
        out = np.empty((6,) + self.grid.physical_shape)
        order = (3, 4, None, 5, 6, 7)
        for n, m in enumerate(order):
            if m is None:
                continue
            kernels.spectral_input(self.c, self.kx, self.ky, self.kz, m, self._scratch)
            self.backend.inverse(self._scratch, out[n])
        out[2] = -out[0] - out[1]
        return out

    def subgrid_dissipation(self) -> float:
        """``eps_sgs = <2 nu_sgs S:S>`` [m^2/s^3]; 0 without a sub-grid model."""
        if not self.with_strain:
            return 0.0
        s = self.strain_physical()
        ss = s[0] ** 2 + s[1] ** 2 + s[2] ** 2 + 2.0 * (s[3] ** 2 + s[4] ** 2 + s[5] ** 2)
        nu_t = self.cdelta2 * np.sqrt(2.0 * ss)
        return 2.0 * self.backend.global_sum(nu_t * ss) / ss.size

    def max_divergence(self) -> float:
        """``max |div u|`` on the grid [1/s]."""
        d = self._scratch
        d[...] = 1j * (self.kx[:, None, None] * self.c[0] + self.ky[None, :, None] * self.c[1]
                       + self.kz[None, None, :] * self.c[2])
        out = np.empty(self.grid.physical_shape)
        self.backend.inverse(d, out)
        return self.backend.global_max(np.abs(out))

    def is_finite(self) -> bool:
        return bool(np.isfinite(self.kinetic_energy()))


class _Unforced:
    @staticmethod
    def add(solver, c, rate):
        pass
