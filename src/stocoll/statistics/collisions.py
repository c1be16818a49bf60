"""Statistics of the collisions of a cloud (paper Figs. 4, 8, 10–12, Table 3, Eqs. 16, 42, 45, 55).

Accumulated from the collision records of every sub-step (pre-collision
velocities ``v1``, ``v2``, fluid velocities seen ``u_f1``, ``u_f2``, normal ``k``
from 1 to 2):

- collision frequency per particle ``f_c = m N_coll / (N T)`` per statistics interval, ``m``
  the real particles per collision (2 for DPS pairs, 1 for a real particle and its fictitious partner);
- ``|w| = |v1 - v2|`` PDF (Fig. 11) and mean; collision angle ``theta = angle(v1, v2)``
  PDF (Fig. 12) and mean;
- impact parameter: the normal's component across the relative velocity,
  ``b = |k - (k.w^) w^|`` in units of ``d_p``; uniform impact points on the
  cross-section make ``b^2`` uniform on [0, 1] (Fig. 4); and the impact point itself,
  ``(k.t1, k.t2)`` in the frame of :func:`stocoll.collisions.partner.tangent_frame` of ``w^``, as a
  2-D histogram on the unit disk (Fig. 4);
- ``R_pp = <v1.v2> / sqrt(<v1^2><v2^2>)`` over colliding pairs (Eq. 16, Fig. 10);
- ``R_fp^coll`` over colliding particles (Table 3);
- PDFs of ``|v1 - u_f1|`` and ``|v2 - u_f2|`` (Fig. 8); for a stochastic cloud particle 1 is the
  real one and 2 its fictitious partner, both against the fluid the real one sees;
- the collisions' share of the budgets of ``q_fp = <v.u_f>`` and ``q_p^2 = <v.v>/2``: each real
  participant's change ``dv = -+F (w.k) k`` gives ``d(v.u_f) = dv.u_f`` and ``d|v|^2 = 2 v.dv + |dv|^2``;
  their mean per participant times ``f_c`` is the rate [m^2/s^3] at which the collisions change the
  cloud's ``q_fp`` and ``q_p^2``. Pairs of the cloud keep ``q_p^2`` (elastic) and change ``q_fp`` only as
  far as the partners see different fluid; a stochastic collision updates the real particle alone, and
  its rates are the model's departure from a pair's.

Theory (per component variance ``sigma_p^2 = 2 q_p^2 / 3``, number density ``n``):
Eq. 45 ``f = 4 sqrt(pi) g0 d^2 n sigma_p sqrt(1 - R_fp^2)``; Eq. 42 (Abrahamson) the same
with ``R_fp = 0``; ``g0`` = 1 (paper) and Carnahan–Starling both reported.
"""

from __future__ import annotations

import numpy as np

from ..collisions.frequency import radial_distribution
from ..collisions.partner import collision_changes

W_EDGES = np.linspace(0.0, 3.0, 151)        # m/s
ANGLE_EDGES = np.linspace(0.0, np.pi, 91)   # rad
B2_EDGES = np.linspace(0.0, 1.0, 21)
SLIP_EDGES = np.linspace(0.0, 2.0, 101)     # m/s
IMPACT_EDGES = np.linspace(-1.0, 1.0, 41)   # impact point / d_p, both axes

COLLISION_VARIABLES: dict[str, tuple[str, str]] = {
    "collision_frequency": ("1/s", "collisions per particle per second f_c over the last interval"),
    "collision_frequency_eq45": ("1/s", "Eq. 45 with g0 = 1 and the cloud's R_fp"),
    "collision_frequency_eq45_cs": ("1/s", "Eq. 45 with the Carnahan-Starling g0"),
    "collision_frequency_eq42": ("1/s", "Eq. 42 (Abrahamson, R_fp = 0), g0 = 1"),
    "mean_relative_velocity": ("m/s", "mean |v1 - v2| of colliding pairs (running)"),
    "mean_collision_angle": ("rad", "mean angle between v1 and v2 of colliding pairs (running)"),
    "r_pp": ("1", "R_pp of colliding pairs (running, Eq. 16)"),
    "r_fp_coll": ("1", "R_fp over colliding particles (running, Table 3)"),
    "collisions_total": ("1", "collisions since the start"),
    "collision_frequency_normalised": ("1", "f_c / (4 sqrt(pi) d^2 n sigma_f@p), Eq. 55 left side"),
    "collision_frequency_eq55": ("1", "sqrt(eta_r) / (1 + eta_r), Eq. 55 right side"),
    "max_overlap": ("1", "largest overlap between two spheres at the sampling time, in d_p"),
    "ghost_collision_frequency": ("1/s", "contacts per particle per second the straight paths would have had with "
                                  "no collision resolved (ghost collisions), pairs of the cloud only"),
    "collision_frequency_eq45_g": ("1/s", "Eq. 45 times the measured g(d_p) (pair statistics) instead of g0"),
    "collision_source_qfp": ("m^2/s^3", "rate of change of q_fp = <v.u_f> by the collisions over the last interval"),
    "collision_source_qp2": ("m^2/s^3", "rate of change of q_p^2 = <v.v>/2 by the collisions over the last "
                             "interval"),
}

#: overlaps above this (in d_p) at a sampling time are reported as warnings
OVERLAP_TOLERANCE = 1e-6


class CollisionStatistics:
    """Running collision statistics of one cloud; see the module docstring.

    ``participants``: real particles per recorded collision (2 for DPS, 1 for stochastic models).
    ``start_time`` [s]: the PDFs and running means take collisions from this time on (spin-up
    excluded); the collision counts behind the frequency are always kept.
    """

    def __init__(self, participants: int = 2, start_time: float = 0.0):
        self.participants = int(participants)
        self.start_time = float(start_time)
        self.total = 0
        self.interval_count = 0
        self.ghosts = 0  # contacts of straight paths (ghost collisions), pairs of the cloud only
        self.interval_ghosts = 0
        self.sums = np.zeros(9)  # |w|, angle, v1.v2, v1^2, v2^2, v.uf, v^2, uf^2 (both partners), pairs
        self.h_w = np.zeros(W_EDGES.size - 1, dtype=np.int64)
        self.h_angle = np.zeros(ANGLE_EDGES.size - 1, dtype=np.int64)
        self.h_b2 = np.zeros(B2_EDGES.size - 1, dtype=np.int64)
        self.h_slip1 = np.zeros(SLIP_EDGES.size - 1, dtype=np.int64)
        self.h_slip2 = np.zeros(SLIP_EDGES.size - 1, dtype=np.int64)
        self.h_impact = np.zeros((IMPACT_EDGES.size - 1,) * 2, dtype=np.int64)
        self.budget = np.zeros(3)  # this interval: sum of d(v.u_f), of d|v|^2, recorded participants

    def add(self, rec: dict, uf: np.ndarray, time: float = np.inf) -> None:
        """Add the DPS records of one sub-step; ``uf`` (3, n) the fluid velocity seen at the end of the push."""
        self.add_records(rec["v1"], rec["v2"], rec["k"], uf[:, rec["p"]], uf[:, rec["q"]], rec["collisions"], time,
                         rec["candidates"])

    def add_records(self, v1, v2, k, f1, f2, collisions: int, time: float = np.inf, ghosts: int = 0,
                    factors=None) -> None:
        """Add recorded collisions: pre-collision velocities ``v1, v2``, normals ``k`` (1 to 2), fluid seen
        ``f1, f2``, all (3, m); ``collisions`` the number that happened (>= m if some were not recorded);
        ``time`` [s] of the records (before ``start_time`` only the count and the budget are kept); ``ghosts``
        the contacts the straight paths would have had without collisions; ``factors`` (2, 1) or (2, m) the
        partners' update factors (:class:`~stocoll.collisions.model.CollisionRecords`; ``None``: 1)."""
        m = v1.shape[1]
        self.total += int(collisions)
        self.interval_count += int(collisions)
        self.ghosts += int(ghosts)
        self.interval_ghosts += int(ghosts)
        if m == 0:
            return
        w = v1 - v2
        self._add_budget(v1, v2, k, f1, f2, w, np.ones((2, 1)) if factors is None else np.asarray(factors))
        if time < self.start_time:
            return
        wn = np.sqrt(np.sum(w * w, axis=0))
        n1 = np.sqrt(np.sum(v1 * v1, axis=0))
        n2 = np.sqrt(np.sum(v2 * v2, axis=0))
        cosang = np.clip(np.sum(v1 * v2, axis=0) / np.maximum(n1 * n2, 1e-300), -1.0, 1.0)
        ang = np.arccos(cosang)
        what = w / np.maximum(wn, 1e-300)
        kn = np.sum(k * what, axis=0)
        b2 = np.clip(1.0 - kn * kn, 0.0, 1.0)
        t1, t2 = _tangent_frames(what)
        self.sums += [wn.sum(), ang.sum(), np.sum(v1 * v2), np.sum(v1 * v1), np.sum(v2 * v2),
                      np.sum(v1 * f1) + np.sum(v2 * f2), np.sum(v1 * v1) + np.sum(v2 * v2),
                      np.sum(f1 * f1) + np.sum(f2 * f2), m]
        self.h_w += np.histogram(wn, W_EDGES)[0]
        self.h_angle += np.histogram(ang, ANGLE_EDGES)[0]
        self.h_b2 += np.histogram(b2, B2_EDGES)[0]
        self.h_impact += np.histogram2d(np.sum(k * t1, axis=0), np.sum(k * t2, axis=0),
                                        [IMPACT_EDGES, IMPACT_EDGES])[0].astype(np.int64)
        if self.participants == 2:
            # a pair of the cloud is labelled (1, 2) by the contact search, which puts 2 preferentially on one
            # side; the tangent frame of -w is not that of w turned over, so one labelling alone biases the map
            # (a gradient along t1): both labellings, (k, w) and (-k, -w), make it symmetric
            s1, s2 = _tangent_frames(-what)
            self.h_impact += np.histogram2d(-np.sum(k * s1, axis=0), -np.sum(k * s2, axis=0),
                                            [IMPACT_EDGES, IMPACT_EDGES])[0].astype(np.int64)
        self.h_slip1 += np.histogram(np.sqrt(np.sum((v1 - f1) ** 2, axis=0)), SLIP_EDGES)[0]
        self.h_slip2 += np.histogram(np.sqrt(np.sum((v2 - f2) ** 2, axis=0)), SLIP_EDGES)[0]

    def _add_budget(self, v1, v2, k, f1, f2, w, factors) -> None:
        """The changes of ``v.u_f`` and ``|v|^2`` of the real participants (see the module docstring)."""
        de, dc = collision_changes(v1, w, k, f1, factors[0])
        if self.participants == 2:
            # the pair's |v1|^2 + |v2|^2 from v1 = v2 + w: 2 (F2 - F1) j (v2.k) + (F1^2 + F2^2 - 2 F1) j^2,
            # j = w.k, which is exactly 0 for equal elastic spheres (F = 1) rather than a rounding residue
            f_1, f_2 = factors[0], factors[1]
            j = np.sum(w * k, axis=0)
            de = 2.0 * (f_2 - f_1) * j * np.sum(v2 * k, axis=0) + (f_1 * f_1 + f_2 * f_2 - 2.0 * f_1) * j * j
            dc = dc + collision_changes(v2, w, k, f2, -f_2)[1]
        self.budget += [dc.sum(), de.sum(), self.participants * v1.shape[1]]

    def compute(self, count: int, interval_time: float, volume: float, diameter: float, q_p2: float,
                r_fp: float, q_fatp2: float = np.nan, eta_r: float = np.nan) -> dict[str, float]:
        """Scalars for the time series; resets the interval counter."""
        n = count / volume
        alpha = n * np.pi * diameter**3 / 6
        g0_cs = radial_distribution("carnahan_starling", alpha)
        sigma = np.sqrt(2.0 * q_p2 / 3.0)
        base = 4.0 * np.sqrt(np.pi) * diameter**2 * n * sigma
        corr = np.sqrt(max(1.0 - r_fp**2, 0.0)) if np.isfinite(r_fp) else np.nan
        s = self.sums
        pairs = s[8]
        out = {
            "collision_frequency": self.participants * self.interval_count / (count * interval_time) if interval_time > 0 else np.nan,
            "collision_frequency_eq45": base * corr,
            "collision_frequency_eq45_cs": base * corr * g0_cs,
            "collision_frequency_eq42": base,
            "mean_relative_velocity": s[0] / pairs if pairs else np.nan,
            "mean_collision_angle": s[1] / pairs if pairs else np.nan,
            "r_pp": s[2] / np.sqrt(s[3] * s[4]) if pairs else np.nan,
            "r_fp_coll": s[5] / np.sqrt(s[6] * s[7]) if pairs and s[6] * s[7] > 0 else np.nan,
            "collisions_total": float(self.total),
        }
        fc = out["collision_frequency"]
        b = self.budget
        out["collision_source_qfp"] = fc * b[0] / b[2] if b[2] else (0.0 if fc == 0 else np.nan)
        out["collision_source_qp2"] = fc * 0.5 * b[1] / b[2] if b[2] else (0.0 if fc == 0 else np.nan)
        self.budget[...] = 0.0
        if self.participants == 2:
            out["ghost_collision_frequency"] = (2 * self.interval_ghosts / (count * interval_time)
                                                if interval_time > 0 else np.nan)
            self.interval_ghosts = 0
        sigma_f = np.sqrt(2.0 * q_fatp2 / 3.0)
        norm = 4.0 * np.sqrt(np.pi) * diameter**2 * n * sigma_f
        out["collision_frequency_normalised"] = out["collision_frequency"] / norm if norm > 0 else np.nan
        out["collision_frequency_eq55"] = np.sqrt(eta_r) / (1.0 + eta_r) if np.isfinite(eta_r) else np.nan
        self.interval_count = 0
        return out

    def pdf_variables(self) -> dict:
        def density(h, e):
            t = h.sum()
            return h / (t * np.diff(e)) if t else np.zeros(h.size)

        mid = lambda e: 0.5 * (e[1:] + e[:-1])  # noqa: E731
        return {
            "w_bin": (("w_bin",), mid(W_EDGES), {"units": "m/s", "long_name": "|v1 - v2|"}),
            "pdf_relative_velocity": (("w_bin",), density(self.h_w, W_EDGES),
                                      {"long_name": "PDF of |w| of colliding pairs (Fig. 11)"}),
            "angle_bin": (("angle_bin",), mid(ANGLE_EDGES), {"units": "rad", "long_name": "angle(v1, v2)"}),
            "pdf_collision_angle": (("angle_bin",), density(self.h_angle, ANGLE_EDGES),
                                    {"long_name": "PDF of the collision angle (Fig. 12)"}),
            "b2_bin": (("b2_bin",), mid(B2_EDGES), {"long_name": "squared impact parameter (b/d_p)^2"}),
            "pdf_impact_b2": (("b2_bin",), density(self.h_b2, B2_EDGES),
                              {"long_name": "PDF of (b/d_p)^2; 1 for impact points uniform on the cross-section"}),
            "coll_slip_bin": (("coll_slip_bin",), mid(SLIP_EDGES), {"units": "m/s", "long_name": "|v - u_f|"}),
            "pdf_collision_slip": (("coll_slip_bin",), density(self.h_slip1 + self.h_slip2, SLIP_EDGES),
                                   {"long_name": "PDF of |v1 - u_f1| and |v2 - u_f2| of colliding pairs (Fig. 8)"}),
            "pdf_collision_slip_1": (("coll_slip_bin",), density(self.h_slip1, SLIP_EDGES),
                                     {"long_name": "PDF of |v1 - u_f1|: (real) particle 1 (Fig. 8, solid)"}),
            "pdf_collision_slip_2": (("coll_slip_bin",), density(self.h_slip2, SLIP_EDGES),
                                     {"long_name": "PDF of |v2 - u_f2|: particle 2, the fictitious partner of a "
                                                   "stochastic model against u_f1 (Fig. 8, dashed)"}),
            "impact_bin": (("impact_bin",), mid(IMPACT_EDGES), {"long_name": "impact point / d_p on the "
                                                                             "collision plane"}),
            "impact_bin_2": (("impact_bin_2",), mid(IMPACT_EDGES), {"long_name": "impact point / d_p, second "
                                                                                 "tangent"}),
            "impact_points": (("impact_bin", "impact_bin_2"), self.h_impact.astype(float),
                              {"long_name": "2-D histogram of the impact points (k.t1, k.t2) (Fig. 4); pairs of the cloud "
                                            "counted with both labellings"}),
        }

    def state(self) -> dict:
        return {"total": self.total, "interval_count": self.interval_count, "sums": self.sums.copy(),
                "budget": self.budget.copy(),
                "ghosts": self.ghosts, "interval_ghosts": self.interval_ghosts,
                **{k: getattr(self, k).copy() for k in _HISTOGRAMS}}

    def load_state(self, d: dict) -> None:
        self.total = int(d["total"])
        self.interval_count = int(d["interval_count"])
        self.ghosts = int(d.get("ghosts", 0))  # absent in checkpoints of earlier versions
        self.interval_ghosts = int(d.get("interval_ghosts", 0))
        self.budget[...] = d.get("budget", 0.0)
        for k in ("sums", *_HISTOGRAMS):
            getattr(self, k)[...] = d[k]


_HISTOGRAMS = ("h_w", "h_angle", "h_b2", "h_slip1", "h_slip2", "h_impact")


def _tangent_frames(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`stocoll.collisions.partner.tangent_frame` of unit vectors ``n`` (3, m)."""
    s = np.where(n[2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (s + n[2])
    b = n[0] * n[1] * a
    return (np.array([1.0 + s * n[0] ** 2 * a, s * b, -s * n[0]]), np.array([b, s + n[1] ** 2 * a, -n[1]]))
