"""Settings of the stochastic collision models (SOP, CSOP; paper Sect. 2.5, 3), declared beside them."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import field_validator, model_validator

from ..fields import Section
from ..fields import setting as _field
from .correlation import RPP_MODELS
from .frequency import FREQUENCY_ALGORITHMS, G0_MODELS


class StochasticConfig(Section):
    """Settings of a stochastic collision model (``collisions = 'sop'`` or ``'csop'``; paper Sect. 2.5, 3).

    The statistics the model needs are estimated on-line from the cloud
    (``'online'``) or given as numbers; see ``stocoll.collisions.estimates``.
    Names (``frequency``, ``rpp_model``, ``g0``) resolve through the registries
    :data:`~stocoll.collisions.FREQUENCY_ALGORITHMS`,
    :data:`~stocoll.collisions.RPP_MODELS` and
    :data:`~stocoll.collisions.G0_MODELS`.
    """

    frequency: str = _field(
        "lfa", "-", "collision frequency algorithm: 'lfa' (local, Eq. 36) or 'gfa' (global, Eq. 45)")
    number_density: Literal["local", "global"] = _field(
        "local", "-", "LFA: n_p from the 3x3x3 grid cells around the particle, or global (paper: global for "
        "cases III, IV)")
    rpp_model: str = _field(
        "sommerfeld", "-", "R_pp model: Sommerfeld Eq. 17, Zaichik Eqs. 52-53, R_fp^2 Eq. 51, or 'constant'")
    rpp: float = _field(0.5, "-", "R_pp of the 'constant' model", ge=-1, le=1, allow_inf_nan=False)
    zaichik_z: float | Literal["flow"] = _field(
        0.4, "-", "Zaichik's z = tau_T / T_L (paper: 0.4), or 'flow' to take it from the run's Taylor and "
        "Lagrangian times")
    g0: str = _field(
        "one", "-", "radial distribution at contact g0: 1 (the paper) or Carnahan-Starling at the cloud's "
        "volume fraction")
    subcells: int = _field(
        1, "-", "pair model: collision cells per grid cell along each axis (DSMC's subcells): pairs formed "
        "within cells of side dx / subcells, so partners are nearer", ge=1, le=16)
    lists: Literal["auto", "step", "push"] = _field(
        "auto", "-", "pair model: cell lists made once per fluid step ('step', at its start), after every push "
        "('push', the present positions), or 'auto' (push with subcells > 1, else step)")
    pairing: Literal["random", "nearest", "closest"] = _field(
        "random", "-", "pair model: the shuffled particles of a cell paired first with second, third with "
        "fourth, ... ('random', DSMC's pairs), each in the shuffled order with the nearest of those not yet "
        "paired ('nearest', DSMC's nearest-neighbour selection in disjoint pairs), or the closest two first, "
        "then the closest two of the rest, ... ('closest')")
    collide_every: int = _field(
        1, "pushes", "pair model: the pairs collide after every this many pushes, over the collision time step "
        "collide_every x the push's sub-step (it must divide numerics.particle_substeps)", ge=1, le=1000)
    acceptance: Literal["poisson", "linear"] = _field(
        "poisson", "-", "pair model: a pair's collision probability from its expected collisions x in the "
        "collision time step, P = 1 - exp(-x) (Eq. 46: the chance of one or more) or P = min(1, x) (DSMC's: "
        "the expected number, for at most one collision per pair and pass)")
    covariance: Literal["error", "project"] = _field(
        "error", "-", "CSOP with R_pp < 2 R_fp^2 - 1 (outside Eq. 26): stop with an error, or 'project' onto "
        "R_pp = 2 R_fp^2 - 1")
    residual_correlation: float | Literal["cells"] = _field(
        0.0, "-", "CSOP on the fluid's state ('csop-acceleration', 'csop-fluid-acceleration'): the correlation "
        "of the partner's residual v - B s with the real particle's, beyond the fluid's state s: a number in "
        "(-1, 1) (0: the partner is independent of the particle given s), or 'cells' (on-line, from the pairs "
        "of the cloud's particles that share a grid cell)")
    start_step: int = _field(0, "steps", "no stochastic collisions before this fluid step (paper: 100)", ge=0)
    start_time: float = _field(0.0, "s", "no stochastic collisions before this time", ge=0, allow_inf_nan=False)
    weight: float = _field(1.0, "-", "real particles represented by each computational particle (parcels): "
                           "scales n_p of the partners", gt=0, le=1e9, allow_inf_nan=False)
    estimates_window: float = _field(0.01, "s", "time constant of the running averages of the on-line "
                                     "estimates", gt=0, allow_inf_nan=False)
    estimates: Literal["global", "cells"] = _field(
        "global", "-", "on-line sigma_p, sigma_f, R_fp of the whole cloud (homogeneous flows), or per cell of "
        "estimate_cells^3 cubic cells (each partner drawn with its cell's)")
    estimate_cells: int = _field(4, "-", "cells per side for estimates = 'cells'", ge=1, le=16)
    q_p2: float | Literal["online"] = _field("online", "m^2/s^2", "particle kinetic energy q_p^2 the model "
                                             "uses: 'online' or a number")
    q_fatp2: float | Literal["online"] = _field("online", "m^2/s^2", "kinetic energy of the fluid seen q_f@p^2 "
                                                "the model uses: 'online' or a number")
    r_fp: float | Literal["online"] = _field("online", "-", "fluid-particle correlation R_fp the model uses: "
                                             "'online' or a number (the paper: from LES-DPS)")
    st_t: float | Literal["online"] = _field("online", "-", "turbulent Stokes number for the R_pp model: "
                                             "'online' (tau_fp^F / T_L) or a number")
    lagrangian_time: float | Literal["eulerian"] = _field(
        "eulerian", "s", "time T_L in St_t = tau_fp^F / T_L: 'eulerian' (the run's Eulerian integral time T_E, "
        "the time the paper's Table 1 gives; 'fluid' is accepted for it), or a number. The particle statistics' "
        "st_t uses the tracers' Lagrangian time instead; both are written, each labelled")
    seed: int | None = _field(None, "-", "seed of the collision random stream (default: the cloud's seed)", ge=0)

    @field_validator("frequency", "rpp_model", "g0")
    @classmethod
    def _registered(cls, value, info):
        registry = {"frequency": FREQUENCY_ALGORITHMS, "rpp_model": RPP_MODELS, "g0": G0_MODELS}[info.field_name]
        if value not in registry:
            raise ValueError(registry.unknown_message(value, with_parameter=False))
        return value

    @field_validator("lagrangian_time", mode="before")
    @classmethod
    def _eulerian(cls, value):
        return "eulerian" if value == "fluid" else value  # the name earlier versions wrote

    @model_validator(mode="after")
    def _values(self):
        bounds = {"q_p2": (0.0, math.inf, "online"), "q_fatp2": (0.0, math.inf, "online"),
                  "r_fp": (-1.0, 1.0, "online"), "st_t": (0.0, math.inf, "online"),
                  "lagrangian_time": (0.0, math.inf, "eulerian"), "zaichik_z": (0.0, math.inf, "flow"),
                  "residual_correlation": (-1.0, 1.0, "cells")}
        for name, (lo, hi, word) in bounds.items():
            val = getattr(self, name)
            if not isinstance(val, str) and not (math.isfinite(val) and lo < val < hi):
                raise ValueError(f"stochastic.{name} = {val!r}: must be a number in ({lo:g}, {hi:g}) or {word!r}")
        return self
