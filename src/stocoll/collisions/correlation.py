"""Models of the particle–particle velocity correlation ``R_pp`` of colliding pairs (Eq. 16).

- ``sommerfeld`` (Sommerfeld 2001; paper Eq. 17): ``R_pp = exp(-0.55 St_t^0.4)``;
- ``zaichik`` (Zaichik et al. 2003; paper Eqs. 52–53), small particles (``f(d_p) = 1``):
  ``R_pp = f_u = (2 St_t + z^2) / (2 St_t + 2 St_t^2 + z^2)``, ``z = tau_T / T_L``
  (Taylor time over Lagrangian integral time; 0.4 in the paper's cases);
- ``rfp2`` (paper Eq. 51, from the particle-pair distribution Eq. 43): ``R_pp = R_fp^2``;
- ``constant``: a given value.

``St_t = tau_fp^F / T_L`` (turbulent Stokes number). All return a float in [0, 1].
"""

from __future__ import annotations

import math

from ..registry import Registry

#: R_pp models: name -> function ``(st_t, r_fp, z, constant) -> R_pp`` (NaN where its inputs are not known)
RPP_MODELS = Registry("R_pp model", "stochastic.rpp_model")


def sommerfeld(st_t: float) -> float:
    """Eq. 17."""
    return math.exp(-0.55 * max(st_t, 0.0) ** 0.4)


def zaichik(st_t: float, z: float) -> float:
    """Eqs. 52–53 with ``f(d_p) = 1``."""
    s = max(st_t, 0.0)
    return (2.0 * s + z * z) / (2.0 * s + 2.0 * s * s + z * z) if (s > 0 or z != 0) else 1.0


def rfp2(r_fp: float) -> float:
    """Eq. 51."""
    return r_fp * r_fp


@RPP_MODELS.register("sommerfeld")
def rpp_sommerfeld(st_t: float, r_fp: float, z: float, constant: float) -> float:
    """``R_pp = exp(-0.55 St_t^0.4)`` (Eq. 17); NaN while ``St_t`` is not known."""
    return sommerfeld(st_t) if math.isfinite(st_t) else math.nan


@RPP_MODELS.register("zaichik")
def rpp_zaichik(st_t: float, r_fp: float, z: float, constant: float) -> float:
    """``R_pp = (2 St_t + z^2) / (2 St_t + 2 St_t^2 + z^2)`` (Eqs. 52–53, ``f(d_p) = 1``); NaN while unknown."""
    return zaichik(st_t, z) if math.isfinite(st_t) and math.isfinite(z) else math.nan


@RPP_MODELS.register("rfp2")
def rpp_rfp2(st_t: float, r_fp: float, z: float, constant: float) -> float:
    """``R_pp = R_fp^2`` (Eq. 51, from the particle-pair distribution of Eq. 43)."""
    return rfp2(r_fp)


@RPP_MODELS.register("constant")
def rpp_constant(st_t: float, r_fp: float, z: float, constant: float) -> float:
    """``R_pp`` = the given ``constant`` (``rpp = ...`` in the configuration)."""
    return constant


def r_pp(model: str, *, st_t: float = math.nan, r_fp: float = math.nan, z: float = 0.4,
         constant: float = math.nan) -> float:
    """``R_pp`` from the named model of :data:`RPP_MODELS` (see the module docstring); NaN inputs give NaN."""
    return RPP_MODELS.resolve(model)(st_t, r_fp, z, constant)
