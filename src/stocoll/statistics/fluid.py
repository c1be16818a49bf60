"""Statistics of the resolved turbulence.

Definitions (isotropic turbulence, Pope 2000, ch. 6), all from the resolved
LES field; ``nu`` is the molecular kinematic viscosity:

- ``q_f^2 = <u.u>/2`` [m^2/s^2], ``u' = sqrt(2 q_f^2 / 3)`` [m/s];
- ``eps_res = 2 nu <S:S>``, ``eps_sgs = <2 nu_sgs S:S>``, ``eps = eps_res + eps_sgs`` [m^2/s^3];
- ``E(kappa)``: kinetic energy per unit wavenumber in shells of width
  ``kappa0 = 2 pi / L``, so that ``sum E kappa0 = q_f^2``;
- Taylor microscale ``lambda = sqrt(15 nu u'^2 / eps_res)`` (from the resolved
  velocity gradients, its definition), ``Re_lambda = u' lambda / nu``, Taylor
  time ``tau_T = lambda / u'``;
- longitudinal integral length ``L_11 = pi / (2 u'^2) int E(kappa)/kappa dkappa``,
  ``Re_L = u' L_11 / nu``; also ``Re_L,eps = q_f^4 / (nu eps)``;
- Kolmogorov scales from the total dissipation: ``eta = (nu^3/eps)^(1/4)``,
  ``tau_eta = (nu/eps)^(1/2)``, ``v_eta = (nu eps)^(1/4)``; ``kappa_max eta``;
- large-eddy turnover ``T_L11 = L_11 / u'``;
- Eulerian integral time ``T_E = int_0^tau0 R_E(tau) dtau``, ``R_E`` the temporal
  autocorrelation of the velocity at fixed points, integrated to its first zero
  crossing ``tau0`` (or the whole window if it has none), see
  :class:`EulerianAutocorrelation`.
"""

from __future__ import annotations

import numpy as np

from ..backend import SerialBackend

#: name -> (units, long name) of every scalar statistic written to the time series
FLUID_VARIABLES: dict[str, tuple[str, str]] = {
    "q_f2": ("m^2/s^2", "resolved turbulence kinetic energy q_f^2 = <u'.u'>/2 (u' = u - <u>)"),
    "u_rms": ("m/s", "rms velocity per component u' = sqrt(2 q_f^2 / 3)"),
    "eps_res": ("m^2/s^3", "resolved dissipation 2 nu <S:S>"),
    "eps_sgs": ("m^2/s^3", "sub-grid dissipation <2 nu_sgs S:S>"),
    "eps": ("m^2/s^3", "total dissipation eps_res + eps_sgs"),
    "injection": ("m^2/s^3", "power of the forcing <f.u>"),
    "taylor_microscale": ("m", "Taylor microscale sqrt(15 nu u'^2 / eps_res)"),
    "re_lambda": ("1", "Taylor Reynolds number u' lambda / nu"),
    "taylor_time": ("s", "Taylor time scale lambda / u'"),
    "integral_length": ("m", "longitudinal integral length L_11 from E(kappa)"),
    "re_l": ("1", "turbulent Reynolds number u' L_11 / nu"),
    "re_l_eps": ("1", "turbulent Reynolds number q_f^4 / (nu eps)"),
    "eddy_turnover_time": ("s", "large-eddy time L_11 / u'"),
    "eta": ("m", "Kolmogorov length (nu^3 / eps)^(1/4)"),
    "tau_eta": ("s", "Kolmogorov time (nu / eps)^(1/2)"),
    "v_eta": ("m/s", "Kolmogorov velocity (nu eps)^(1/4)"),
    "kmax_eta": ("1", "resolution kappa_max eta (kappa_max of the dealiased grid)"),
    "eulerian_integral_time": ("s", "Eulerian integral time T_E from the temporal autocorrelation (running)"),
    "max_divergence": ("1/s", "max |div u| on the grid"),
    "cfl": ("1", "CFL number dt max(|u|+|v|+|w|) / dx"),
    "coupling_power": ("m^2/s^3", "power <u.f_p>/rho_f of the two-way coupled particles' force of the last step, at "
                                  "its start (negative: they take energy from the flow)"),
    "mean_u_x": ("m/s", "mean fluid velocity <u_x> (zero unless two-way coupled particles settle)"),
    "mean_u_y": ("m/s", "mean fluid velocity <u_y>"),
    "mean_u_z": ("m/s", "mean fluid velocity <u_z>"),
}


def energy_spectrum(solver) -> np.ndarray:
    """Shell-summed energy spectrum ``E(kappa)`` [m^3/s^2], shape ``(grid.shell_count,)``."""
    grid = solver.grid
    c = solver.c
    density = 0.5 * grid.weight * np.sum(c.real**2 + c.imag**2, axis=0)
    return solver.backend.sum_over_ranks(grid.shell_spectrum(density)) / grid.box.kappa0


class FluidStatistics:
    """Instantaneous statistics of the solver's state (see the module docstring)."""

    def __init__(self, autocorrelation: "EulerianAutocorrelation | None" = None):
        self.autocorrelation = autocorrelation

    def compute(self, solver) -> dict[str, float]:
        """The statistics of the module docstring for the solver's current state, name -> value.

        The names, units and meanings are those of ``stocoll.statistics.fluid.FLUID_VARIABLES`` (``q_f2`` [m^2/s^2],
        ``eps`` [m^2/s^3], ``eta`` [m], ...). ``eulerian_integral_time`` [s] comes from the attached autocorrelation
        (NaN without one); a quantity undefined for the state (no energy, no dissipation) is NaN or inf. On MPI
        ranks every rank gets the same values (collective).
        """
        nu = solver.viscosity
        grid = solver.grid
        mean = solver.mean_velocity()
        q = solver.kinetic_energy() - 0.5 * float(mean @ mean)
        urms = np.sqrt(2.0 * q / 3.0)
        eps_res = solver.resolved_dissipation()
        eps_sgs = solver.subgrid_dissipation()
        eps = eps_res + eps_sgs
        spec = energy_spectrum(solver)
        kap = grid.shell_wavenumbers
        dk = grid.box.kappa0
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = np.sqrt(15.0 * nu * urms**2 / eps_res) if eps_res > 0 else np.nan
            l11 = np.pi / (2.0 * urms**2) * np.sum(spec[1:] / kap[1:]) * dk if urms > 0 else np.nan
            eta = (nu**3 / eps) ** 0.25 if eps > 0 else np.nan
            tau_eta = np.sqrt(nu / eps) if eps > 0 else np.nan
            out = {
                "q_f2": q,
                "u_rms": urms,
                "eps_res": eps_res,
                "eps_sgs": eps_sgs,
                "eps": eps,
                "injection": float(getattr(solver.forcing, "injection", 0.0)),
                "taylor_microscale": lam,
                "re_lambda": urms * lam / nu if nu > 0 else np.inf,
                "taylor_time": lam / urms if urms > 0 else np.nan,
                "integral_length": l11,
                "re_l": urms * l11 / nu if nu > 0 else np.inf,
                "re_l_eps": q**2 / (nu * eps) if nu > 0 and eps > 0 else np.inf,
                "eddy_turnover_time": l11 / urms if urms > 0 else np.nan,
                "eta": eta,
                "tau_eta": tau_eta,
                "v_eta": (nu * eps) ** 0.25,
                "kmax_eta": grid.kmax_dealiased * eta,
                "eulerian_integral_time": self.autocorrelation.integral_time() if self.autocorrelation else np.nan,
                "coupling_power": float(solver.particle_power),
                "mean_u_x": float(mean[0]),
                "mean_u_y": float(mean[1]),
                "mean_u_z": float(mean[2]),
                "max_divergence": solver.max_divergence(),
                "cfl": solver.cfl,
            }
        return {k: float(v) for k, v in out.items()}


class RunningAutocorrelation:
    """On-line estimate of ``R(tau) = <a(t).a(t+tau)> / <a.a>`` from samples of a vector signal.

    Each sample (``(3, m)``: ``m`` points or particles, followed in a fixed
    order) is correlated with the last ``lags - 1`` samples kept in a ring
    buffer, accumulating ``sum a(t).a(t - j dt_s)`` and counts per lag ``j``.
    The estimate uses all sample pairs of the run at every lag; it is exact
    arithmetic on the samples, so a checkpoint restores it and a resumed run
    continues identically.

    Parameters
    ----------
    samples : int       ``m``
    interval : int      steps between samples
    lags : int          samples kept (window = (lags - 1) * interval * dt)
    dt : float          fluid time step [s]
    """

    def __init__(self, samples: int, interval: int, lags: int, dt: float):
        self.interval = int(interval)
        self.lags = int(max(lags, 2))
        self.sample_dt = self.interval * dt
        self.buffer = np.zeros((self.lags, 3, samples))
        self.sums = np.zeros(self.lags)
        self.counts = np.zeros(self.lags, dtype=np.int64)
        self.samples = 0

    def add(self, a: np.ndarray) -> None:
        """Add one sample, shape (3, m)."""
        self.buffer[self.samples % self.lags] = a
        for j in range(min(self.samples + 1, self.lags)):
            past = self.buffer[(self.samples - j) % self.lags]
            self.sums[j] += float(np.sum(a * past))
            self.counts[j] += a.shape[1]
        self.samples += 1

    def correlation(self) -> tuple[np.ndarray, np.ndarray]:
        """``(tau [s], R(tau))`` over the lags with data."""
        ok = self.counts > 0
        if not ok[0]:
            return np.zeros(0), np.zeros(0)
        r = np.where(ok, self.sums / np.maximum(self.counts, 1), np.nan)
        r = r / r[0]
        tau = np.arange(self.lags) * self.sample_dt
        return tau[ok], r[ok]

    def integral_time(self) -> float:
        """Trapezoidal integral of ``R`` up to its first zero crossing (or the whole window) [s]."""
        tau, r = self.correlation()
        if tau.size < 2:
            return float("nan")
        neg = np.flatnonzero(r <= 0)
        if neg.size:
            k = neg[0]
            # integrate to the interpolated zero crossing
            t0 = tau[k - 1] + r[k - 1] / (r[k - 1] - r[k]) * (tau[k] - tau[k - 1])
            return float(np.trapezoid(r[:k], tau[:k]) + 0.5 * r[k - 1] * (t0 - tau[k - 1]))
        return float(np.trapezoid(r, tau))

    def state(self) -> dict:
        """Checkpoint state: the ring buffer of the last samples (lags, 3, m), the sums and counts per lag, and
        the number of samples so far.
        """
        return {"buffer": self.buffer.copy(), "sums": self.sums.copy(), "counts": self.counts.copy(),
                "samples": self.samples}

    def load_state(self, d: dict) -> None:
        """Restore the checkpoint state of :meth:`state` (of an estimator with the same ``lags`` and ``m``)."""
        self.buffer[...] = d["buffer"]
        self.sums[...] = d["sums"]
        self.counts[...] = d["counts"]
        self.samples = int(d["samples"])


class EulerianAutocorrelation(RunningAutocorrelation):
    """``R_E(tau)`` of the velocity at fixed grid points (for ``T_E``).

    About ``points`` points on a regular sub-lattice (every ``N // m``-th point
    per direction, ``m = points^(1/3)``).
    """

    def __init__(self, grid_points: int, points: int, interval: int, lags: int, dt: float):
        m = max(1, min(grid_points, int(round(points ** (1 / 3)))))
        self.stride = max(1, grid_points // m)
        n = len(range(0, grid_points, self.stride)) ** 3
        super().__init__(n, interval, lags, dt)

    def sample(self, velocity: np.ndarray, backend=None) -> None:
        """Add one sample from the physical velocity (3, N, N, N) (this rank's block of it with its ``backend``)."""
        self.add((backend or SerialBackend).sublattice(velocity, self.stride))
