"""Statistics of a particle cloud that need no collisions (paper Sect. 4 and Eqs. 21, 47–50).

Notation of ``shared/paper/equations.md``: ``v`` particle velocity, ``u_f`` the
(undisturbed, interpolated) fluid velocity seen by the particle; HIT has zero
mean, so the moments are of the velocities themselves.

- ``q_p^2 = <v.v>/2``, ``q_f@p^2 = <u_f.u_f>/2``, ``q_fp = <v.u_f>`` [m^2/s^2];
- ``R_fp = q_fp / sqrt(4 q_p^2 q_f@p^2)`` (Eq. 21);
- ``tau_fp^F = <1/tau_p>^-1`` with ``tau_p = rho_p d^2 / (18 mu_f f_D(Re_p))`` [s];
- ``tau_f@p^t``: integral of the autocorrelation of ``u_f`` along particle
  paths (running estimate, :class:`~stocoll.statistics.fluid.RunningAutocorrelation`
  over a fixed sample of particles) [s]; for a tracer cloud this is the fluid
  Lagrangian integral time ``T_L``;
- ``eta_r = tau_f@p^t / tau_fp^F``, ``St_t = tau_fp^F / T_L`` (needs a tracer cloud);
- theory (Eqs. 49, 50): ``q_fp / (2 q_f@p^2) = eta_r / (1 + eta_r)`` and ``q_p^2 = q_fp / 2``.

PDFs (Fig. 2) are accumulated after ``pdf_start_time``: of the velocity
components of ``v`` and ``u_f``, each normalised by its standard deviation at
the sampling time, and of the slip ``|v - u_f|`` normalised by the rms
fluid velocity seen per component.
"""

from __future__ import annotations

import numpy as np

from ..particles.moments import cloud_moments
from .fluid import RunningAutocorrelation

PARTICLE_VARIABLES: dict[str, tuple[str, str]] = {
    "q_p2": ("m^2/s^2", "particle kinetic energy q_p^2 = <v.v>/2"),
    "q_fatp2": ("m^2/s^2", "kinetic energy of the fluid seen q_f@p^2 = <u_f.u_f>/2"),
    "q_fp": ("m^2/s^2", "fluid-particle covariance q_fp = <v.u_f>"),
    "r_fp": ("1", "fluid-particle correlation R_fp = q_fp / sqrt(4 q_p^2 q_f@p^2) (Eq. 21)"),
    "tau_fp_f": ("s", "mean particle response time tau_fp^F = <1/tau_p>^-1"),
    "re_p": ("1", "mean particle Reynolds number <Re_p>"),
    "slip_rms": ("m/s", "rms slip velocity sqrt(<|v - u_f|^2>)"),
    "tau_fatp_t": ("s", "Lagrangian integral time of the fluid seen tau_f@p^t (running estimate)"),
    "eta_r": ("1", "eta_r = tau_f@p^t / tau_fp^F"),
    "st_t": ("1", "turbulent Stokes number tau_fp^F / T_L (T_L from the tracer cloud)"),
    "qfp_ratio": ("1", "q_fp / (2 q_f@p^2), Eq. 49 left side"),
    "qfp_ratio_theory": ("1", "eta_r / (1 + eta_r), Eq. 49 right side"),
    "qp2_theory": ("m^2/s^2", "q_fp / 2, Eq. 50"),
    "mean_v_x": ("m/s", "mean particle velocity <v_x> (with gravity: the settling velocity is the fluid's mean_u_x "
                        "minus this, along g)"),
    "mean_v_y": ("m/s", "mean particle velocity <v_y>"),
    "mean_v_z": ("m/s", "mean particle velocity <v_z>"),
    "mean_uf_x": ("m/s", "mean fluid velocity seen <u_f,x> (preferential sweeping makes it differ from the fluid's)"),
    "mean_uf_y": ("m/s", "mean fluid velocity seen <u_f,y>"),
    "mean_uf_z": ("m/s", "mean fluid velocity seen <u_f,z>"),
}

COMPONENT_EDGES = np.linspace(-6.0, 6.0, 121)
SLIP_EDGES = np.linspace(0.0, 8.0, 161)


class ParticleStatistics:
    """Per-cloud statistics, PDFs and the Lagrangian autocorrelation of the fluid seen.

    Parameters
    ----------
    count : int               particles in the cloud
    samples : int             particles followed for the autocorrelation (the lowest ids)
    interval, lags : int      autocorrelation sampling (steps) and buffer length
    dt : float                fluid time step [s]
    """

    def __init__(self, count: int, samples: int, interval: int, lags: int, dt: float):
        self.samples = int(min(samples, count))
        self.autocorrelation = RunningAutocorrelation(self.samples, max(interval, 1), lags, dt) if interval else None
        self.pdf_v = np.zeros(COMPONENT_EDGES.size - 1, dtype=np.int64)
        self.pdf_uf = np.zeros(COMPONENT_EDGES.size - 1, dtype=np.int64)
        self.pdf_slip = np.zeros(SLIP_EDGES.size - 1, dtype=np.int64)
        self.pdf_samples = 0

    def sample_autocorrelation(self, cloud) -> None:
        idx = np.flatnonzero(cloud.ids < self.samples)
        idx = idx[np.argsort(cloud.ids[idx], kind="stable")]
        self.autocorrelation.add(cloud.uf[:, idx])

    def compute(self, cloud) -> dict[str, float]:
        """The statistics of ``cloud`` (a :class:`~stocoll.particles.cloud.ParticleCloud`) now."""
        vv, ff, vf, inv_tau, w, re = cloud_moments(cloud, cloud.mover.drag_law)
        tau_f = 0.0 if cloud.mover.tracer else 1.0 / inv_tau
        tau_t = self.autocorrelation.integral_time() if self.autocorrelation is not None else np.nan
        eta = tau_t / tau_f if tau_f > 0 else np.inf
        out = {
            "q_p2": 0.5 * vv,
            "q_fatp2": 0.5 * ff,
            "q_fp": vf,
            "r_fp": vf / np.sqrt(vv * ff) if vv > 0 and ff > 0 else np.nan,
            "tau_fp_f": tau_f,
            "re_p": float(np.mean(re)),
            "slip_rms": float(np.sqrt(np.mean(w * w))),
            "tau_fatp_t": tau_t,
            "eta_r": eta,
            "qfp_ratio": vf / ff if ff > 0 else np.nan,
            "qfp_ratio_theory": eta / (1.0 + eta) if np.isfinite(eta) else 1.0,
            "qp2_theory": 0.5 * vf,
        }
        for i, axis in enumerate("xyz"):
            out[f"mean_v_{axis}"] = float(np.mean(cloud.v[i])) if cloud.count else np.nan
            out[f"mean_uf_{axis}"] = float(np.mean(cloud.uf[i])) if cloud.count else np.nan
        return out

    def accumulate_pdfs(self, cloud) -> None:
        v, uf = cloud.v, cloud.uf
        sv = np.sqrt(np.mean(v * v, axis=1, keepdims=True))
        sf = np.sqrt(np.mean(uf * uf, axis=1, keepdims=True))
        if np.all(sv > 0):
            self.pdf_v += np.histogram(v / sv, COMPONENT_EDGES)[0]
        if np.all(sf > 0):
            self.pdf_uf += np.histogram(uf / sf, COMPONENT_EDGES)[0]
            w = np.sqrt(np.sum((uf - v) ** 2, axis=0)) / np.sqrt(np.mean(sf**2))
            self.pdf_slip += np.histogram(w, SLIP_EDGES)[0]
        self.pdf_samples += 1

    def pdf_variables(self) -> dict:
        """Normalised PDFs as ``name -> (dims, data, attrs)`` for the output file."""
        def density(counts, edges):
            total = counts.sum()
            return counts / (total * np.diff(edges)) if total else np.zeros(counts.size)

        cc = 0.5 * (COMPONENT_EDGES[1:] + COMPONENT_EDGES[:-1])
        sc = 0.5 * (SLIP_EDGES[1:] + SLIP_EDGES[:-1])
        out = {
            "component_bin": (("component_bin",), cc, {"long_name": "velocity component / its std"}),
            "slip_bin": (("slip_bin",), sc, {"long_name": "|v - u_f| / rms fluid velocity seen per component"}),
            "pdf_v": (("component_bin",), density(self.pdf_v, COMPONENT_EDGES),
                      {"long_name": "PDF of particle velocity components, normalised (Fig. 2)"}),
            "pdf_uf": (("component_bin",), density(self.pdf_uf, COMPONENT_EDGES),
                       {"long_name": "PDF of fluid-seen velocity components, normalised (Fig. 2)"}),
            "pdf_slip": (("slip_bin",), density(self.pdf_slip, SLIP_EDGES),
                         {"long_name": "PDF of the slip |v - u_f|, normalised"}),
        }
        if self.autocorrelation is not None:
            tau, r = self.autocorrelation.correlation()
            out["lag"] = (("lag",), tau, {"units": "s", "long_name": "time lag"})
            out["lagrangian_autocorrelation"] = (("lag",), r, {"long_name": "autocorrelation of u_f along paths"})
        return out

    def state(self) -> dict:
        d = {"pdf_v": self.pdf_v.copy(), "pdf_uf": self.pdf_uf.copy(), "pdf_slip": self.pdf_slip.copy(),
             "pdf_samples": self.pdf_samples}
        if self.autocorrelation is not None:
            d["autocorrelation"] = self.autocorrelation.state()
        return d

    def load_state(self, d: dict) -> None:
        self.pdf_v[...] = d["pdf_v"]
        self.pdf_uf[...] = d["pdf_uf"]
        self.pdf_slip[...] = d["pdf_slip"]
        self.pdf_samples = int(d["pdf_samples"])
        if self.autocorrelation is not None:
            self.autocorrelation.load_state(d["autocorrelation"])
