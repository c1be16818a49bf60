"""The fictitious collision partner of the stochastic models: its velocity and its position.

Velocity (per component, homogeneous flow with zero mean velocity):

- ``SOP`` (Sommerfeld 2001; paper Eq. 15):
  ``v2 = R_pp v1 + sqrt(sigma_p^2) sqrt(1 - R_pp^2) xi``;
- ``CSOP`` (paper Eqs. 18–30): ``(v1, u_f, v2)`` jointly Gaussian with covariance
  (Eq. 18)

      [[sigma_p^2, s_fp, s_pp], [s_fp, sigma_f^2, s_fp], [s_pp, s_fp, sigma_p^2]],

  ``R_fp = s_fp / (sigma_f sigma_p)``, ``R_pp = s_pp / sigma_p^2``; from its
  Cholesky factor, given the real particle's ``v1`` and the fluid ``u_f`` it sees
  (Eq. 30),

      v2 = a v1 + b (sigma_p / sigma_f) u_f + c sigma_p xi,
      a = R_pp - R_fp^2 (1 - R_pp) / (1 - R_fp^2),   b = R_fp (1 - R_pp) / (1 - R_fp^2),
      c = sqrt((1 - R_pp)(1 + R_pp - 2 R_fp^2) / (1 - R_fp^2)).

  ``c^2 >= 0`` is Eq. 26, ``R_pp >= 2 R_fp^2 - 1``: outside it the matrix is
  not a covariance. ``R_fp = 0`` gives SOP; ``R_pp = R_fp^2`` (Eq. 51) gives
  Eq. 54, ``v2 = R_fp (sigma_p/sigma_f) u_f + sqrt(1 - R_fp^2) sigma_p xi``.

``sigma_p^2 = <v.v>/3`` and ``sigma_f^2 = <u_f.u_f>/3`` are per-component variances
[m^2/s^2]. The kernels take ``(a, b sigma_p/sigma_f, c sigma_p)``
from :func:`partner_coefficients`.

Position (paper Eqs. 31–35, ``equations.md`` section 7): the impact point is
uniform on the collision cross-section, ``beta ~ U[0, 1]``,
``alpha ~ U[0, 2 pi)``; with ``n = w/|w|``, ``w = v1 - v2``, and a tangent frame
``(t1, t2)`` that is well defined for every ``n`` (:func:`tangent_frame`; the
paper's ``t1 = (1, 1, -(n_x + n_y)/n_z)`` divides by ``n_z``), the collision
normal from the real particle to the partner is

    k = sqrt(1 - beta) n + sqrt(beta) (cos(alpha) t1 + sin(alpha) t2),

so the partner, at ``x1 + d_p k``, is on the approaching side (``k.w > 0``) and
``(b/d_p)^2 = beta`` is uniform.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..registry import Registry

_INL = dict(cache=True, inline="always")

#: partner models: name -> function ``(r_fp, r_pp, sigma_p2, sigma_f2, covariance) -> (a, b', c', R_pp used)``
PARTNER_MODELS = Registry("partner model", "particles.collisions")


class CovarianceError(ValueError):
    """The requested (R_fp, R_pp) do not make Eq. 18 a covariance matrix (Eq. 26)."""


def partner_coefficients(model: str, r_fp: float, r_pp: float, sigma_p2: float, sigma_f2: float,
                         covariance: str = "error") -> tuple[float, float, float, float]:
    """``(a, b sigma_p/sigma_f, c sigma_p, R_pp used)`` of the partner velocity (see the module docstring).

    ``model`` a name of :data:`PARTNER_MODELS` ('sop' or 'csop'); ``r_fp`` in (-1, 1), ``r_pp`` in [-1, 1];
    ``sigma_p2``, ``sigma_f2`` per-component variances [m^2/s^2] (> 0, except
    ``sigma_f2`` may be 0 when ``r_fp = 0``). ``covariance``: 'error' raises
    :class:`CovarianceError` outside Eq. 26; 'project' moves ``R_pp`` onto the
    nearest valid value, ``max(R_pp, 2 R_fp^2 - 1)`` (then ``c = 0``).
    """
    coefficients = PARTNER_MODELS.resolve(model)
    return coefficients(r_fp, r_pp, sigma_p2, sigma_f2, covariance)


def _check(name: str, value: float) -> None:
    if not (math.isfinite(value) and -1.0 <= value <= 1.0):
        raise CovarianceError(f"{name} = {value!r}: must be a number in [-1, 1]")


def _sigma_p(sigma_p2: float) -> float:
    if not (math.isfinite(sigma_p2) and sigma_p2 >= 0):
        raise CovarianceError(f"particle velocity variance sigma_p^2 = {sigma_p2!r} m^2/s^2: must be >= 0")
    return math.sqrt(sigma_p2)


@PARTNER_MODELS.register("sop")
def sop_coefficients(r_fp: float, r_pp: float, sigma_p2: float, sigma_f2: float = 0.0,
                     covariance: str = "error") -> tuple[float, float, float, float]:
    """Eq. 15: ``(R_pp, 0, sigma_p sqrt(1 - R_pp^2), R_pp)``; the fluid seen is ignored."""
    _check("R_pp", r_pp)
    sp = _sigma_p(sigma_p2)
    return r_pp, 0.0, sp * math.sqrt(max(1.0 - r_pp * r_pp, 0.0)), r_pp


@PARTNER_MODELS.register("csop")
def csop_coefficients(r_fp: float, r_pp: float, sigma_p2: float, sigma_f2: float,
                      covariance: str = "error") -> tuple[float, float, float, float]:
    """Eq. 30 from the Cholesky factor of Eq. 18 (see the module docstring)."""
    _check("R_pp", r_pp)
    _check("R_fp", r_fp)
    sp = _sigma_p(sigma_p2)
    if abs(r_fp) >= 1.0:
        raise CovarianceError(f"R_fp = {r_fp!r}: CSOP needs |R_fp| < 1 (the partner would be the fluid itself)")
    bound = 2.0 * r_fp * r_fp - 1.0
    if r_pp < bound:
        if covariance != "project":
            raise CovarianceError(
                f"R_pp = {r_pp:.4g} with R_fp = {r_fp:.4g} is outside Eq. 26 (R_pp >= 2 R_fp^2 - 1 = {bound:.4g}): "
                "Eq. 18 would not be a covariance matrix. Choose another R_pp model or set "
                "covariance = 'project' to use the nearest valid R_pp")
        r_pp = bound
    one = 1.0 - r_fp * r_fp
    a = r_pp - r_fp * r_fp * (1.0 - r_pp) / one
    b = r_fp * (1.0 - r_pp) / one
    c = math.sqrt(max((1.0 - r_pp) * (1.0 + r_pp - 2.0 * r_fp * r_fp) / one, 0.0))
    if b != 0.0:
        if not (math.isfinite(sigma_f2) and sigma_f2 > 0):
            raise CovarianceError(f"fluid velocity variance seen sigma_f^2 = {sigma_f2!r} m^2/s^2: must be > 0 "
                                  "when R_fp != 0")
        b *= sp / math.sqrt(sigma_f2)
    return a, b, c * sp, r_pp


def cross_class_coefficients(model: str, r_fp_1: float, r_fp_2: float, r_pp: float, sigma_1_2: float,
                             sigma_2_2: float, sigma_f2: float, covariance: str = "error"
                             ) -> tuple[float, float, float]:
    """``(a, b', c')`` of a partner of another size class: ``v2 = a v1 + b' u_f + c' xi``.

    ``(v1, u_f, v2)`` jointly Gaussian per component with variances ``sigma_1^2, sigma_f^2, sigma_2^2``
    [m^2/s^2] and correlations ``R_fp,1`` (``v1`` with ``u_f``), ``R_fp,2`` (``v2`` with the same ``u_f``) and
    ``R_pp`` (``v1`` with ``v2``); ``v2`` given ``(v1, u_f)`` (CSOP) is, with
    ``A = (R_pp - R_fp,1 R_fp,2) / (1 - R_fp,1^2)``, ``B = (R_fp,2 - R_fp,1 R_pp) / (1 - R_fp,1^2)``,
    ``C^2 = 1 - (R_pp^2 - 2 R_fp,1 R_fp,2 R_pp + R_fp,2^2) / (1 - R_fp,1^2)``:
    ``a = A sigma_2 / sigma_1``, ``b' = B sigma_2 / sigma_f``, ``c' = C sigma_2``. Equal classes give Eq. 30;
    SOP ignores the fluid (``R_fp = 0``: ``a = R_pp sigma_2 / sigma_1``, ``c' = sigma_2 sqrt(1 - R_pp^2)``).
    ``C^2 < 0`` is not a covariance: :class:`CovarianceError`, or ``C = 0`` with ``covariance = 'project'``.
    """
    PARTNER_MODELS.resolve(model)
    for name, value in (("R_fp", r_fp_1), ("R_fp", r_fp_2), ("R_pp", r_pp)):
        _check(name, value)
    s1 = _sigma_p(sigma_1_2)
    s2 = _sigma_p(sigma_2_2)
    r1, r2 = (0.0, 0.0) if model == "sop" else (r_fp_1, r_fp_2)
    if abs(r1) >= 1.0:
        raise CovarianceError(f"R_fp = {r1!r}: CSOP needs |R_fp| < 1 (the partner would be the fluid itself)")
    one = 1.0 - r1 * r1
    a = (r_pp - r1 * r2) / one
    b = (r2 - r1 * r_pp) / one
    c2 = 1.0 - (r_pp * r_pp - 2.0 * r1 * r2 * r_pp + r2 * r2) / one
    if c2 < -1e-12 and covariance != "project":
        raise CovarianceError(
            f"R_pp = {r_pp:.4g} between size classes with R_fp = {r_fp_1:.4g} and {r_fp_2:.4g}: the joint "
            f"covariance of (v1, u_f, v2) is not positive (C^2 = {c2:.4g}); set covariance = 'project' to use C = 0")
    if b != 0.0:
        if not (math.isfinite(sigma_f2) and sigma_f2 > 0):
            raise CovarianceError(f"fluid velocity variance seen sigma_f^2 = {sigma_f2!r} m^2/s^2: must be > 0 "
                                  "when R_fp != 0")
        b *= s2 / math.sqrt(sigma_f2)
    a = a * s2 / s1 if s1 > 0 else 0.0
    return a, b, math.sqrt(max(c2, 0.0)) * s2


@njit(**_INL)
def tangent_frame(n0, n1, n2):
    """Unit vectors ``t1, t2`` (as six floats) completing the unit vector ``n`` to a right-handed orthonormal frame.

    Branchless except for the sign of ``n_z`` (Duff et al., J. Comput. Graph. Tech. 6(1), 2017):
    well defined and continuous away from ``n_z = 0``, and exact for every ``n``.
    """
    s = 1.0 if n2 >= 0.0 else -1.0
    a = -1.0 / (s + n2)
    b = n0 * n1 * a
    return 1.0 + s * n0 * n0 * a, s * b, -s * n0, b, s + n1 * n1 * a, -n1


@njit(**_INL)
def impact_normal(n0, n1, n2, beta, alpha):
    """Collision normal ``k`` from the real particle to its partner (see the module docstring)."""
    a0, a1, a2, b0, b1, b2 = tangent_frame(n0, n1, n2)
    cn = math.sqrt(1.0 - beta)
    sb = math.sqrt(beta)
    ca = sb * math.cos(alpha)
    sa = sb * math.sin(alpha)
    return cn * n0 + ca * a0 + sa * b0, cn * n1 + ca * a1 + sa * b1, cn * n2 + ca * a2 + sa * b2


def elastic_changes(v: np.ndarray, v2: np.ndarray, uf: np.ndarray, rng: np.random.Generator):
    """One elastic collision of each real particle with its partner, drawn on the host (for analysis and tests).

    ``v``, ``v2``, ``uf``: (3, n) real-particle, partner and fluid-seen
    velocities [m/s]. The impact point is uniform on the cross-section (``beta``
    uniform, Eq. 31) and the normal on the approaching side, as the kernel
    draws them; the real particle's new velocity is ``v - (w.k) k``.
    Returns the changes of ``|v|^2`` and of ``v . u_f`` [m^2/s^2] and ``|w|``
    [m/s], each (n,): weighting them by ``|w|`` (times the local ``n_p``)
    averages them over the collisions the LFA would select.
    """
    w = v - v2
    wa = np.linalg.norm(w, axis=0)
    wh = w / np.where(wa > 0, wa, 1.0)
    beta = rng.random(v.shape[1])
    t = rng.standard_normal(v.shape)
    t -= np.sum(t * wh, axis=0) * wh
    t /= np.linalg.norm(t, axis=0)
    k = np.sqrt(1.0 - beta) * wh + np.sqrt(beta) * t
    de, dc = collision_changes(v, w, k, uf)
    return de, dc, wa


def collision_changes(v: np.ndarray, w: np.ndarray, k: np.ndarray, uf: np.ndarray, factor=1.0):
    """Changes of ``|v|^2`` and of ``v . u_f`` [m^2/s^2], each (n,), of a particle of velocity ``v`` hit along
    the normal ``k`` at the relative velocity ``w``: ``dv = -F (w.k) k`` (``F = (1 + e_c) m_2 / (m_1 + m_2)``;
    1 for equal elastic spheres; the other partner of a pair has ``-F`` with its own ``F``), so
    ``d|v|^2 = 2 v.dv + |dv|^2`` and ``d(v.u_f) = dv.u_f``. All arrays (3, n); ``factor`` a number or (n,)."""
    dv = -factor * np.sum(w * k, axis=0) * k
    return np.sum(2.0 * v * dv + dv * dv, axis=0), np.sum(dv * uf, axis=0)
