"""On-line estimates of the statistics the stochastic collision models need.

The partner velocity (Eqs. 15, 30) and the global frequency (Eq. 45) need the
cloud's per-component variances ``sigma_p^2 = <v.v>/3``, ``sigma_f^2 = <u_f.u_f>/3``
(fluid seen), its correlation ``R_fp = <v.u_f> / sqrt(<v.v><u_f.u_f>)``, and,
for the ``R_pp`` models, ``St_t = tau_fp^F / T_L`` with
``tau_fp^F = <1/tau_p>^-1``. The paper took ``R_fp`` from an LES–DPS run; here
each is either given as a constant or estimated from the particles themselves
while the run goes: the moments ``<v.v>, <u_f.u_f>, <v.u_f>, <1/tau_p>`` of the
cloud (global: the flow is homogeneous) after every fluid step, smoothed by an
exponential running average of time constant ``window``
(``m <- m + (1 - exp(-dt/window)) (sample - m)``; the first sample starts it),
and the statistics formed from the smoothed moments.
"""

from __future__ import annotations

import math

import numpy as np

#: the moments kept, in this order
MOMENTS = ("vv", "ff", "vf", "inv_tau")


class ModelStatistics:
    """Running moments of one cloud and the model inputs formed from them.

    ``given``: optional constants overriding the estimates, keys ``q_p2``,
    ``q_fatp2`` [m^2/s^2], ``r_fp``, ``st_t`` [-] (``None`` = on-line).
    """

    def __init__(self, window: float, given: dict[str, float | None] | None = None):
        if not (window > 0 and math.isfinite(window)):
            raise ValueError(f"estimates window = {window!r} s: must be a positive number")
        self.window = float(window)
        self.given = {k: v for k, v in (given or {}).items() if v is not None}
        self.moments = np.full(len(MOMENTS), np.nan)
        self.samples = 0

    def update(self, sample, dt: float) -> None:
        """Blend in one sample of the moments (sequence of four floats) taken ``dt`` seconds after the last."""
        s = np.asarray(sample, dtype=float)
        if self.samples == 0:
            self.moments[...] = s
        else:
            self.moments += -math.expm1(-dt / self.window) * (s - self.moments)
        self.samples += 1

    @property
    def sigma_p2(self) -> float:
        return 2.0 * self.given["q_p2"] / 3.0 if "q_p2" in self.given else self.moments[0] / 3.0

    @property
    def sigma_f2(self) -> float:
        return 2.0 * self.given["q_fatp2"] / 3.0 if "q_fatp2" in self.given else self.moments[1] / 3.0

    @property
    def r_fp(self) -> float:
        if "r_fp" in self.given:
            return self.given["r_fp"]
        vv, ff, vf, _ = self.moments
        return float(vf / math.sqrt(vv * ff)) if vv > 0 and ff > 0 else 0.0

    @property
    def tau_fp(self) -> float:
        """``tau_fp^F = <1/tau_p>^-1`` [s]."""
        return float(1.0 / self.moments[3]) if self.moments[3] > 0 else math.inf

    def st_t(self, lagrangian_time: float) -> float:
        """``St_t = tau_fp^F / T_L`` (or the given constant)."""
        if "st_t" in self.given:
            return self.given["st_t"]
        return self.tau_fp / lagrangian_time if lagrangian_time > 0 else math.nan

    def state(self) -> dict:
        return {"moments": self.moments.copy(), "samples": self.samples}

    def load_state(self, d: dict) -> None:
        self.moments[...] = d["moments"]
        self.samples = int(d["samples"])
