"""Pseudo-spectral LES of incompressible flow in a periodic cube.

Equations (paper Eqs. 1–5, kinematic form, ``nu = mu_f / rho_f``):

    div u = 0,
    du/dt = -div(u u) - grad(p)/rho_f + div(2 (nu + nu_sgs) S) + f + f_p / rho_f,

with ``f`` the forcing and ``f_p`` the two-way coupled particles' force per unit
volume (:meth:`FluidSolver.set_particle_force`: constant over a step, its mean
including the mean pressure gradient that balances their weight).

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
2. for each stage (the first reuses the physical velocity of :meth:`velocity`
   when it was asked for, and records the CFL number): velocity (and strain) to physical space, flux ``T``
   (and in the same pass the per-plane maxima of the CFL number), forward transform, projected divergence,
   the particles' force if set, forcing; the stage value from the integrating-factor combination;
3. the new coefficients, ``forcing.end_step`` (its power over the step), ``t += dt``, ``step += 1``; the cached physical
   velocity is invalidated.
"""

from __future__ import annotations

import numpy as np

from ..backend import SerialBackend
from ..grid import SpectralGrid
from . import kernels
from .forcing import NoForcing
from .timestepping import SCHEMES, ButcherTableau, IntegratingFactorRK


class SimulationDiverged(RuntimeError):
    """The fluid state is no longer finite or the CFL number exceeded its limit."""


class FluidSolver:
    """State and right-hand side of the spectral LES.

    Parameters
    ----------
    grid : SpectralGrid
        The backend's grid (on MPI ranks, this rank's block: every array below is the block's).
    backend : SerialBackend or DistributedBackend
        Transforms and reductions.
    viscosity : float
        Kinematic viscosity ``nu = mu_f / rho_f`` [m^2/s], >= 0.
    sgs : Smagorinsky or NoSGS
    forcing : Forcing
        The forcing scheme (see :class:`~stocoll.fluid.Forcing`).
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
        self.weight1d = grid.weight.ravel().copy()
        self.scale = 1.0 / grid.n**3
        ix, iy, iz = grid.integer_wavenumbers
        self.nx_int, self.ny_int, self.nz_int = ix.ravel().copy(), iy.ravel().copy(), iz.ravel().copy()
        self.cutoff = grid.dealias_cutoff
        self.kappa0 = grid.box.kappa0
        max_n2 = int(3 * (grid.n // 2) ** 2)
        self.integrator = IntegratingFactorRK(self.tableau, self.kappa0, max_n2, self.viscosity, self.dt)

        b = backend
        s = self.tableau.stages
        self.c = b.zeros_spectral(3)
        self.time = 0.0
        self.step_index = 0
        self.cfl = 0.0
        # work arrays: 5 spectral (flux), 8 physical (u, S, overwritten by the flux),
        # stage rates, stage value; the backend's workers own their scratch arrays
        self._spec = b.empty_spectral(5)
        self._phys = b.empty_physical(8)
        self._rates = b.zeros_spectral(s, 3)
        self._stage = b.zeros_spectral(3)
        # per-plane partial sums of the first index of the (local) physical and spectral arrays
        self._planes = np.empty(grid.local_spectral_shape[0])
        self._planes_physical = np.empty(grid.local_physical_shape[0])
        self._velocity_valid = False
        #: the two-way coupled particles' force per unit mass [m/s^2], projected Fourier coefficients, or None
        self.particle_force = None
        #: its power <u . f_p> / rho_f [m^2/s^3] at the start of the step
        self.particle_power = 0.0
        forcing.prepare(self)

    # --------------------------------------------------------------- state
    def set_state(self, c: np.ndarray, time: float = 0.0, step_index: int = 0) -> None:
        """Set the velocity coefficients (projected and dealiased here)."""
        self.c[...] = c
        self.project(self.c)
        self.time = float(time)
        self.step_index = int(step_index)
        self._velocity_valid = False

    def set_particle_force(self, force: np.ndarray | None, mean=None) -> None:
        """The two-way coupled particles' force per unit mass of fluid [m/s^2] for the next step: ``force``
        (3, N, N, N; on MPI ranks the rank's physical block) on the grid, ``None`` for none, and ``mean`` (3,)
        added to the mean mode (the mean pressure gradient). Transformed, projected and dealiased once (3
        forward transforms); the same at every stage of the step. Its power ``<u . f_p> / rho_f`` at the
        current state goes to ``particle_power``."""
        if force is None:
            self.particle_force, self.particle_power = None, 0.0
            return
        if self.particle_force is None:
            self.particle_force = self.backend.zeros_spectral(3)
        f = self.particle_force
        self.backend.forward(force, f)
        f *= self.scale
        if mean is not None and self.holds_mean_mode:
            f[:, 0, 0, 0] += np.asarray(mean)
        self.project(f)
        self.particle_power = self.dot(self.c, f)

    def mean_velocity(self, c: np.ndarray | None = None) -> np.ndarray:
        """The mean velocity ``<u>`` [m/s], (3,): the mode ``k = 0`` of ``c`` (default: the state's; every rank
        gets it)."""
        c = self.c if c is None else c
        local = c[:, 0, 0, 0].real.copy() if self.holds_mean_mode else np.zeros(3)
        return np.asarray(self.backend.sum_over_ranks(local), dtype=np.float64)

    @property
    def holds_mean_mode(self) -> bool:
        """Whether this rank's spectral block holds the mode ``k = 0`` (at local index (0, 0, 0))."""
        return bool(self.nx_int[0] == 0 and self.ny_int[0] == 0 and self.nz_int[0] == 0)

    def project(self, c: np.ndarray) -> None:
        """In place: remove the divergence and everything outside the dealiasing mask."""
        self.grid.project(c)
        c *= self.mask
        self.backend.enforce_hermitian(c)

    # ------------------------------------------------------------ physics
    def velocity(self) -> np.ndarray:
        """Fluid velocity on the grid in physical space [m/s], shape (3, N, N, N).

        The returned array is the solver's own buffer: read it, do not keep it
        across a step. It is computed once per step (3 inverse transforms) and
        reused by the first stage of the next step.
        """
        if not self._velocity_valid:
            self._to_physical(self.c, (0, 1, 2))
            self._velocity_valid = True
        return self._phys[:3]

    def _to_physical(self, c: np.ndarray, components) -> None:
        """Inverse-transform the listed inputs of :func:`kernels.spectral_input` into ``_phys``.

        The backend builds each component in scratch and transforms it
        (:meth:`~stocoll.backend.SerialBackend.inverse_built`): a component per worker where each
        worker transforms whole fields, all workers on each component's slabs where the transforms are
        many-threaded.
        """
        phys = self._phys
        self.backend.inverse_built(self._spectral_input(c, components), [phys[m] for m in components])

    def _spectral_input(self, c: np.ndarray, components):
        """The builder of :meth:`~stocoll.backend.SerialBackend.inverse_built` for the listed inputs of
        :func:`kernels.spectral_input` of ``c``."""
        kx, ky, kz = self.kx, self.ky, self.kz

        def build(i, sl, scratch):
            kernels.spectral_input(c[:, sl], kx[sl], ky, kz, components[i], scratch[sl])

        return build

    def rhs(self, c: np.ndarray, out: np.ndarray, reuse_velocity: bool = False) -> None:
        """Non-stiff right-hand side ``N(c) + f`` into ``out`` (3, N, N, Nh).

        With ``reuse_velocity`` the physical velocity already in the buffer
        (from :meth:`velocity`, for these same ``c``) is used as it is.
        The per-plane maxima of ``|u|+|v|+|w|`` of ``c`` are left in ``_planes_physical`` (for the CFL number).
        Transforms: 3 + 5 inverse (velocity, strain) and 5 forward (flux).
        """
        spec, phys, b = self._spec, self._phys, self.backend
        components = (() if reuse_velocity else (0, 1, 2)) + ((3, 4, 5, 6, 7) if self.with_strain else ())
        self._to_physical(c, components)
        cd2, ws, planes = self.cdelta2, self.with_strain, self._planes_physical
        b.map_slabs(lambda w, sl: kernels.momentum_flux(phys[:3, sl], phys[3:8, sl], cd2, phys[3:8, sl], ws,
                                                        planes[sl]))
        b.forward(phys[3:8], spec)
        kx, ky, kz, scale = self.kx, self.ky, self.kz, self.scale
        ix, iy, iz, cut, k0 = self.nx_int, self.ny_int, self.nz_int, self.cutoff, self.kappa0
        b.map_slabs(lambda w, sl: kernels.projected_divergence(spec[:, sl], kx[sl], ky, kz, ix[sl], iy, iz, cut, k0,
                                                                scale, out[:, sl]))
        if self.particle_force is not None:
            fp = self.particle_force
            b.map_slabs(lambda w, sl: kernels.add_scaled(out[:, sl], fp[:, sl], 1.0))
        self.forcing.add(self, c, out)

    def nonlinear_term(self, c: np.ndarray) -> np.ndarray:
        """``N(c)`` alone (no forcing), as a new array; for tests and diagnostics."""
        out = self.backend.zeros_spectral(3)
        forcing, self.forcing = self.forcing, NoForcing()
        try:
            self.rhs(c, out)
        finally:
            self.forcing = forcing
        self._velocity_valid = False
        return out

    def step(self) -> None:
        """Advance one time step ``dt`` (see the module docstring for the order of work)."""
        c0, b = self.c, self.backend
        self.forcing.begin_step(self, c0, self.dt)
        s = self.tableau.stages
        for i in range(s):
            if i == 0:
                # the velocity transforms join the strain ones unless velocity() already did them
                self.rhs(c0, self._rates[0], reuse_velocity=self._velocity_valid)
                # the flux kernel left the per-plane maxima of |u|+|v|+|w| of the step's start
                self.cfl = self.dt * b.global_max(self._planes_physical) / self.grid.box.spacing
            else:
                self._combine(i)
                self.rhs(self._stage, self._rates[i])
        self._combine(s)
        self.c, self._stage = self._stage, self.c
        self.forcing.end_step(self, self.c, self.dt)
        self.time += self.dt
        self.step_index += 1
        self._velocity_valid = False

    def _combine(self, i: int) -> None:
        """Stage value ``i`` (or the new state for ``i = stages``) into ``_stage``."""
        f0, which, weights, n = self.integrator.stage_factors[i]
        c0, rates, out = self.c, self._rates, self._stage
        ix, iy, iz = self.nx_int, self.ny_int, self.nz_int
        self.backend.map_slabs(lambda w, sl: kernels.stage_combination(c0[:, sl], ix[sl], iy, iz, f0, rates[:, :, sl],
                                                                       which, weights, n, out[:, sl]))

    # ------------------------------------------------------- diagnostics
    def kinetic_energy(self, c: np.ndarray | None = None) -> float:
        """Resolved kinetic energy ``q_f^2 = <u.u>/2`` [m^2/s^2] (Parseval)."""
        c = self.c if c is None else c
        return 0.5 * self.dot(c, c)

    def dot(self, a: np.ndarray, b: np.ndarray) -> float:
        """``<a . b>`` in physical space of two spectral fields (Parseval)."""
        planes, w1 = self._planes, self.weight1d
        self.backend.map_slabs(lambda w, sl: kernels.plane_weighted_dot(a[:, sl], b[:, sl], w1, planes[sl]))
        return self.backend.global_sum(planes)

    def resolved_dissipation(self, c: np.ndarray | None = None) -> float:
        """``eps_res = 2 nu <S:S> = nu <|grad u|^2>`` [m^2/s^3] (incompressible, periodic)."""
        c = self.c if c is None else c
        planes, w1, k2 = self._planes, self.weight1d, self.grid.k2
        self.backend.map_slabs(lambda w, sl: kernels.plane_weighted_k2_energy(c[:, sl], k2[sl], w1, planes[sl]))
        return self.viscosity * self.backend.global_sum(planes)

    def energy_rate(self, c: np.ndarray, rate: np.ndarray) -> float:
        """``dq/dt`` of the unforced equations for coefficients ``c`` and non-stiff rate ``rate``."""
        return self.dot(c, rate) - self.resolved_dissipation(c)

    def strain_physical(self) -> np.ndarray:
        """Resolved strain rate [1/s] on the grid, (6, N, N, N), order (11, 22, 33, 12, 13, 23).

        A new array (this rank's block of it); the cached velocity is kept.
        """
        out = self.backend.empty_physical(6)
        order = (0, 1, 3, 4, 5)  # output slots of the inputs 3..7 (S_11, S_22, S_12, S_13, S_23)
        self.backend.inverse_built(self._spectral_input(self.c, (3, 4, 5, 6, 7)), [out[m] for m in order])
        out[2] = -out[0] - out[1]
        return out

    def subgrid_dissipation(self) -> float:
        """``eps_sgs = <2 nu_sgs S:S>`` [m^2/s^3]; 0 without a sub-grid model."""
        if not self.with_strain:
            return 0.0
        s = self.strain_physical()
        ss = s[0] ** 2 + s[1] ** 2 + s[2] ** 2 + 2.0 * (s[3] ** 2 + s[4] ** 2 + s[5] ** 2)
        nu_t = self.cdelta2 * np.sqrt(2.0 * ss)
        return 2.0 * self.backend.global_sum(nu_t * ss) / self.grid.n**3

    def max_divergence(self) -> float:
        """``max |div u|`` on the grid [1/s]."""
        d = self.backend.scratch(0)
        d[...] = 1j * (self.kx[:, None, None] * self.c[0] + self.ky[None, :, None] * self.c[1]
                       + self.kz[None, None, :] * self.c[2])
        out = self.backend.empty_physical()
        self.backend.inverse(d, out)
        return self.backend.global_max(np.abs(out))

    def is_finite(self) -> bool:
        """Whether the state is finite: its resolved kinetic energy (all coefficients, all ranks) is not NaN or Inf."""
        return bool(np.isfinite(self.kinetic_energy()))
