"""Forcing schemes that sustain homogeneous isotropic turbulence, chosen by name.

Each scheme is a small stateful object with four hooks called by
:class:`~stocoll.fluid.solver.FluidSolver`:

``begin_step(solver, c, dt)`` / ``end_step(solver, c, dt)``
    once per step, with the coefficients ``c`` at the start / end of the step;
``add(solver, c_stage, rate)``
    at every Runge–Kutta stage, adds the forcing to the right-hand side;
``state()`` / ``load_state(d)``
    everything a checkpoint needs to continue bit for bit.

:data:`FORCINGS` maps config names to classes.
"""

from __future__ import annotations

import numpy as np

from ..rng import generator_state_from_json, generator_state_to_json, philox
from ..registry import Registry
from . import kernels

#: forcing schemes: name -> class with ``from_config(forcing_config)``
FORCINGS = Registry("forcing scheme", "forcing.scheme")


class Forcing:
    """Base of the forcing schemes: every hook does nothing (subclasses override what they need)."""

    name = "base"
    injection = 0.0  # power of the force [m^2/s^3], for the statistics
    #: the fields of the ``[forcing]`` section the scheme takes, in the order of its constructor
    parameters: tuple[str, ...] = ()

    @classmethod
    def from_config(cls, config) -> "Forcing":
        """The scheme with its :attr:`parameters` read from the ``[forcing]`` section."""
        return cls(**{k: getattr(config, k) for k in cls.parameters})

    def prepare(self, solver) -> None:
        """Set up for ``solver`` (its grid and backend) before the first step; the solver's constructor calls it.

        Nothing here.
        """

    def begin_step(self, solver, c, dt) -> None:
        """Once per step, with the coefficients ``c`` (3, N, N, N//2+1) [m/s] at the start of the step of ``dt`` [s].

        Nothing here. On MPI ranks, ``c`` is the rank's block.
        """

    def end_step(self, solver, c, dt) -> None:
        """Once per step, with the coefficients ``c`` (3, N, N, N//2+1) [m/s] at the end of the step of ``dt`` [s].

        Nothing here. On MPI ranks, ``c`` is the rank's block.
        """

    def add(self, solver, c_stage, rate) -> None:
        """At every Runge–Kutta stage: add the force [m/s^2] to the right-hand side ``rate``, in place.

        ``c_stage`` the stage's coefficients [m/s] and ``rate`` its right-hand side, both (3, N, N, N//2+1) (on MPI
        ranks, the rank's block). Nothing here.
        """

    def state(self) -> dict:
        """Checkpoint state: a dict of arrays and numbers (empty here)."""
        return {}

    def load_state(self, d: dict) -> None:
        """Restore the checkpoint state of :meth:`state` (nothing here)."""

    def describe(self) -> str:
        """One-line human-readable description (here the scheme's ``name``)."""
        return self.name


class NoForcing(Forcing):
    """Decaying turbulence: no forcing."""

    name = "none"


def band_modes(grid, kappa_min: float, kappa_max: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Global indices ``(i, j, l)`` of the resolved half-layout modes with ``kappa_min <= |k| <= kappa_max``.

    Sorted by flat index (the order of ``np.flatnonzero`` on the whole grid),
    found on the cube of integer wavenumbers up to ``kappa_max`` only, with
    ``|k|`` computed as :attr:`SpectralGrid.kmag` computes it.
    """
    n = grid.n
    m = min(int(np.floor(kappa_max / grid.box.kappa0)) + 1, grid.dealias_cutoff)
    if m < 0:
        return (np.zeros(0, dtype=np.int64),) * 3
    ints = np.arange(-m, m + 1)
    ii = np.sort(ints % n)
    ll = np.arange(0, m + 1)
    kx, ky, kz = grid.wavevector
    kmag = np.sqrt(kx[ii, None, None] ** 2 + ky[None, ii, None] ** 2 + kz[None, None, ll] ** 2)
    band = (kmag >= kappa_min) & (kmag <= kappa_max)
    a, b, c = np.nonzero(band)
    return ii[a].astype(np.int64), ii[b].astype(np.int64), ll[c].astype(np.int64)


class TriggeredForcing(Forcing):
    """The paper's triggered forcing (Eq. 4, after Mallouppas et al. 2013).

    ``f = (1/dt) (sqrt(q_wanted) - sqrt(q_computed)) / sqrt(q_wanted) * v_trig``

    ``v_trig`` is a random, divergence-free velocity field confined to the band
    ``kappa_min <= |k| <= kappa_max``. The paper prints neither its spectrum nor
    its time correlation; here (documented choices, all parameters):

    - each band mode follows an Ornstein–Uhlenbeck process in Fourier space,
      ``z <- a z + sqrt(1 - a^2) sigma(k) xi``, ``a = exp(-dt / T_trig)``, with
      ``xi`` complex standard normal per component, so the field is
      exponentially correlated in time with correlation time ``T_trig``;
    - ``sigma(k)^2 ∝ k^(p - 2)`` so the shell spectrum is ``E(k) ∝ k^p`` in the
      band (default ``p = -5/3``);
    - the field is made Hermitian on the ``k_z = 0`` plane, projected onto
      divergence-free fields and scaled so that its kinetic energy
      ``1/2 <v_trig^2>`` equals ``amplitude^2 * q_wanted`` at every step.

    ``q_computed`` is the resolved kinetic energy at the start of the step; the
    force is frozen over the step's stages.

    Parameters
    ----------
    target_energy : float  [m^2/s^2]
    kappa_min, kappa_max : float  [1/m]
    correlation_time : float  [s]
    spectrum_exponent : float
    amplitude : float  energy of ``v_trig`` relative to the target, as a velocity ratio
    seed : int
    """

    name = "triggered"

    parameters = ("target_energy", "kappa_min", "kappa_max", "correlation_time", "spectrum_exponent", "amplitude",
                  "seed")

    def __init__(self, target_energy: float, kappa_min: float, kappa_max: float,
                 correlation_time: float, spectrum_exponent: float = -5.0 / 3.0,
                 amplitude: float = 1.0, seed: int = 0):
        self.target_energy = float(target_energy)
        self.kappa_min = float(kappa_min)
        self.kappa_max = float(kappa_max)
        self.correlation_time = float(correlation_time)
        self.spectrum_exponent = float(spectrum_exponent)
        self.amplitude = float(amplitude)
        self.seed = int(seed)
        self.gain = 0.0  # last controller gain (1/s), for diagnostics
        self.injection = 0.0  # power <f . u> over the last step [m^2/s^3]
        self._work_start = 0.0

    def prepare(self, solver) -> None:
        """Find the band modes, those of this rank's block, and their wavevectors, weights and standard deviations;
        draw the Ornstein–Uhlenbeck modes from their stationary distribution (seeded by ``seed``) and build ``v_trig``.

        Raises ``ValueError`` when the band holds no resolved mode.
        """
        grid = solver.grid
        whole = grid.whole
        i, j, l = band_modes(whole, self.kappa_min, self.kappa_max)
        if i.size == 0:
            raise ValueError(
                f"forcing band {self.kappa_min}..{self.kappa_max} 1/m holds no resolved mode "
                f"(resolved wavenumbers are multiples of {whole.box.kappa0:.4g} 1/m up to "
                f"{whole.kmax_dealiased:.4g} 1/m)")
        self.modes = i.size
        kx, ky, kz = whole.wavevector
        self.kvec = np.stack([kx[i], ky[j], kz[l]])  # (3, M)
        self.k2 = np.sum(self.kvec**2, axis=0)
        self.weight = whole.weight.ravel()[l]
        # per-mode standard deviation for E(k) ∝ k^p: modes per shell ∝ k^2
        self.sigma = np.sqrt(self.k2) ** ((self.spectrum_exponent - 2.0) / 2.0)
        # Hermitian pairs on the k_z = 0 plane: position of (-kx, -ky, 0) in the band list (sorted by flat index)
        flat = np.ravel_multi_index((i, j, l), whole.spectral_shape)
        n = whole.n
        plane0 = l == 0
        self.plane0 = np.flatnonzero(plane0)
        self.mirror = np.searchsorted(flat, np.ravel_multi_index(((-i[plane0]) % n, (-j[plane0]) % n, l[plane0]),
                                                                 whole.spectral_shape))
        # the band modes in this grid's block, and where they sit in its arrays
        (a0, b0), (a1, b1), (a2, b2) = grid.spectral_block or ((0, n), (0, n), (0, n // 2 + 1))
        mine = (i >= a0) & (i < b0) & (j >= a1) & (j < b1) & (l >= a2) & (l < b2)
        self.owned = None if mine.all() else np.flatnonzero(mine)
        self.flat = np.ravel_multi_index((i[mine] - a0, j[mine] - a1, l[mine] - a2), grid.local_spectral_shape)
        self._owned_weight = self.weight if self.owned is None else self.weight[self.owned]
        self.rng = philox(self.seed)
        self.z = self._draw()  # start from the stationary distribution
        self.v = np.empty_like(self.z)
        self._shape_velocity()
        self._rate_view_shape = (3, -1)

    def _owned(self, a: np.ndarray) -> np.ndarray:
        """The columns of a band array (3, M) for the modes of this rank's block."""
        return a if self.owned is None else a[:, self.owned]

    def _draw(self) -> np.ndarray:
        xi = self.rng.standard_normal((2, 3, self.modes))
        return (xi[0] + 1j * xi[1]) * (self.sigma / np.sqrt(2.0))

    def _shape_velocity(self) -> None:
        v = self.z.copy()
        # Hermitian symmetry on k_z = 0: v(k) = (v(k) + conj(v(-k))) / 2
        p, m = self.plane0, self.mirror
        v[:, p] = 0.5 * (v[:, p] + np.conj(v[:, m]))
        # divergence-free projection
        kv = np.sum(self.kvec * v, axis=0) / self.k2
        v -= self.kvec * kv
        energy = 0.5 * np.sum(self.weight * np.abs(v) ** 2)
        self.v[...] = v * np.sqrt(self.amplitude**2 * self.target_energy / energy)

    def begin_step(self, solver, c, dt) -> None:
        """Advance the Ornstein–Uhlenbeck modes by ``dt`` [s] and rebuild ``v_trig``; set the gain (Eq. 4)
        ``(sqrt(q_wanted) - sqrt(q_computed)) / (sqrt(q_wanted) dt)`` [1/s] from the resolved energy of ``c``
        (3, N, N, N//2+1) [m/s], the coefficients at the start of the step.
        """
        a = np.exp(-dt / self.correlation_time)
        self.z *= a
        self.z += np.sqrt(1.0 - a * a) * self._draw()
        self._shape_velocity()
        mean = solver.mean_velocity(c)
        q = max(solver.kinetic_energy(c) - 0.5 * float(mean @ mean), 0.0)  # the turbulence's, not a mean flow's
        qw = self.target_energy
        self.gain = (np.sqrt(qw) - np.sqrt(q)) / (np.sqrt(qw) * dt)
        self._work_start = self._band_dot(solver, c)

    def _band_dot(self, solver, c) -> float:
        """``<v_trig . u>`` from the band modes of the coefficients ``c``."""
        cf = c.reshape(3, -1)[:, self.flat]
        return solver.backend.global_sum(self._owned_weight * (np.conj(cf) * self._owned(self.v)).real)

    def end_step(self, solver, c, dt) -> None:
        """The power injected over the step, ``injection`` [m^2/s^3]: the gain times ``<v_trig . u>``, averaged over
        the start and the end ``c`` of the step (trapezoid: the force is frozen over the step).
        """
        # the force is constant over the step: its work is g <v_trig . (u_n + u_n+1)/2> (trapezoid)
        self.injection = self.gain * 0.5 * (self._work_start + self._band_dot(solver, c))

    def add(self, solver, c_stage, rate) -> None:
        """Add ``gain * v_trig`` [m/s^2] to the band modes of ``rate`` (3, N, N, N//2+1), in place; the same
        at every stage of the step.
        """
        r = rate.reshape(3, -1)
        r[:, self.flat] += self.gain * self._owned(self.v)

    def state(self) -> dict:
        """Checkpoint state: the random generator's state, the Ornstein–Uhlenbeck modes ``z`` (3, modes), the gain
        [1/s], the injected power [m^2/s^3] and ``<v_trig . u>`` [m^2/s^2] at the start of the step.
        """
        return {"rng": generator_state_to_json(self.rng), "z": self.z.copy(),
                "gain": self.gain, "injection": self.injection, "work_start": self._work_start}

    def load_state(self, d: dict) -> None:
        """Restore the checkpoint state of :meth:`state` (after :meth:`prepare`) and rebuild ``v_trig`` from it."""
        generator_state_from_json(self.rng, str(d["rng"]))
        self.z[...] = d["z"]
        self.gain = float(d["gain"])
        self.injection = float(d["injection"])
        self._work_start = float(d["work_start"])
        self._shape_velocity()

    def describe(self) -> str:
        """One-line description: target energy, band and its mode count, correlation time, spectrum exponent and
        amplitude.
        """
        return (f"triggered (Eq. 4): q_wanted={self.target_energy:g} m^2/s^2, band "
                f"{self.kappa_min:g}..{self.kappa_max:g} 1/m ({self.modes} modes), "
                f"T_trig={self.correlation_time:g} s, E(k)~k^{self.spectrum_exponent:.3g}, "
                f"amplitude={self.amplitude:g}")


class LinearForcing(Forcing):
    """Linear forcing ``f = A u`` (Lundgren 2003; Rosales & Meneveau 2005) at fixed energy.

    ``A`` is chosen at every stage so that the resolved energy obeys
    ``dq/dt = (q_target - q) / T_relax`` exactly in continuous time:
    ``A = (-P + (q_target - q) / T_relax) / (2 q)``, ``P`` the energy rate of the
    unforced right-hand side (transfer, molecular and sub-grid dissipation).
    Applied to all resolved modes, as Rosales & Meneveau do.
    """

    name = "linear"
    parameters = ("target_energy", "relaxation_time")

    def __init__(self, target_energy: float, relaxation_time: float):
        self.target_energy = float(target_energy)
        self.relaxation_time = float(relaxation_time)
        self.coefficient = 0.0
        self.injection = 0.0

    def add(self, solver, c_stage, rate) -> None:
        """Add ``A c_stage`` [m/s^2] to ``rate`` (both (3, N, N, N//2+1)), in place.

        ``A`` [1/s] is chosen for this stage so that ``dq/dt = (q_target - q) / T_relax`` (nothing is added when the
        stage's energy ``q`` is 0); the injected power is ``2 A q`` [m^2/s^3].
        """
        # the turbulence's energy and energy rate: a mean flow (settling two-way particles) is not forced
        mean = solver.mean_velocity(c_stage)
        q = solver.kinetic_energy(c_stage) - 0.5 * float(mean @ mean)
        if q <= 0.0:
            self.coefficient = 0.0
            return
        # energy rate of the unforced equations, viscous part included
        p = solver.energy_rate(c_stage, rate) - float(mean @ solver.mean_velocity(rate))
        a = (-p + (self.target_energy - q) / self.relaxation_time) / (2.0 * q)
        self.coefficient = a
        self.injection = 2.0 * a * q
        solver.backend.map_slabs(lambda w, sl: kernels.add_scaled(rate[:, sl], c_stage[:, sl], a))
        if solver.holds_mean_mode:
            rate[:, 0, 0, 0] -= a * c_stage[:, 0, 0, 0]

    def state(self) -> dict:
        """Checkpoint state: the last coefficient ``A`` [1/s] and the injected power [m^2/s^3]."""
        return {"coefficient": self.coefficient, "injection": self.injection}

    def load_state(self, d: dict) -> None:
        """Restore the checkpoint state of :meth:`state`."""
        self.coefficient = float(d["coefficient"])
        self.injection = float(d["injection"])

    def describe(self) -> str:
        """One-line description: target energy [m^2/s^2] and relaxation time [s]."""
        return f"linear (Lundgren): q_target={self.target_energy:g} m^2/s^2, T_relax={self.relaxation_time:g} s"


class ConstantPowerForcing(Forcing):
    """Energy injected at a fixed rate ``P`` into the band ``kappa_min <= |k| <= kappa_max``.

    ``f(k) = A u(k)`` on the band modes, ``A = P / (2 E_band)`` at every stage with ``E_band`` the band's
    kinetic energy, so ``<f . u> = P`` exactly (Alvelius's constant power, deterministic). The kinetic
    energy is not held: it settles where the viscous, sub-grid and (with two-way coupled particles) drag
    dissipations together balance ``P``. The forcing to measure the attenuation of turbulence with.
    """

    name = "power"
    parameters = ("power", "kappa_min", "kappa_max")

    def __init__(self, power: float, kappa_min: float, kappa_max: float):
        self.power = float(power)
        self.kappa_min = float(kappa_min)
        self.kappa_max = float(kappa_max)
        self.injection = 0.0
        self.coefficient = 0.0

    def prepare(self, solver) -> None:
        """The band modes of this rank's block, as a mask on its spectral arrays (``ValueError`` if the band
        holds no resolved mode of the whole grid)."""
        grid = solver.grid
        if band_modes(grid.whole, self.kappa_min, self.kappa_max)[0].size == 0:
            raise ValueError(f"forcing band {self.kappa_min}..{self.kappa_max} 1/m holds no resolved mode")
        k = grid.kmag
        self.mask = ((k >= self.kappa_min) & (k <= self.kappa_max)).astype(np.float64) * solver.mask

    def add(self, solver, c_stage, rate) -> None:
        """Add ``A c_stage`` on the band modes to ``rate`` (both (3, N, N, N//2+1)), in place, with
        ``A = P / (2 E_band)`` [1/s] (nothing while the band holds no energy)."""
        band = c_stage * self.mask
        energy = 0.5 * solver.dot(band, band)
        if energy <= 0.0:
            self.coefficient = 0.0
            return
        self.coefficient = self.power / (2.0 * energy)
        self.injection = self.power
        a = self.coefficient
        solver.backend.map_slabs(lambda w, sl: kernels.add_scaled(rate[:, sl], band[:, sl], a))

    # the same checkpoint state as the linear forcing's: its coefficient and power
    state = LinearForcing.state
    load_state = LinearForcing.load_state

    def describe(self) -> str:
        """One-line description: power [m^2/s^3] and band [1/m]."""
        return f"constant power: P={self.power:g} m^2/s^3 into {self.kappa_min:g}..{self.kappa_max:g} 1/m"


FORCINGS.register("triggered", TriggeredForcing)
FORCINGS.register("linear", LinearForcing)
FORCINGS.register("power", ConstantPowerForcing)
FORCINGS.register("none", NoForcing)
