"""The paper's four cases with every collision model on one flow: the configuration of a reproduction.

One-way coupling lets all clouds share one turbulent flow, so a reproduction
is one run: for each case (``shared/paper/cases.md``; densities of cases II–IV
and volume fractions of II and III are estimates, marked so in the presets)
a DPS cloud and the stochastic clouds SOP-LFA, SOP-GFA, CSOP-LFA, CSOP-GFA of
the same particles, plus tracers; the paper's timing (statistics after
10 ``T_E`` = 0.25 s, stochastic collisions after 100 fluid steps), LFA with
the local ``n_p`` for cases I and II and the global one for III and IV,
Sommerfeld's ``R_pp`` (Eq. 17), ``R_fp`` and the variances on-line.

Scales (``SCALES``):

- ``full``: the paper's particle counts (625 000 / 200 000 per cloud) and flow, 0.6 s;
- ``reduced``: a fifth of the counts (the same for every model, so the
  comparison is like for like; collision frequencies are a fifth), 0.45 s;
- ``smoke``: a 16^3 flow, a few hundred particles, 40 steps: checks the whole
  chain (CI), not the physics.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Scale", "build_config", "build_two_way_configs"]

CASES = {"I": "caseI", "II": "caseII", "III": "caseIII", "IV": "caseIV"}
MODELS = ("dps", "sop-lfa", "sop-gfa", "csop-lfa", "csop-gfa")  # the paper's
# beyond the paper, run when asked for: the LFA with a real neighbour as the partner (collisions.neighbour),
# random pairs of each grid cell updated together (collisions.pairs), and those pairs with Enskog's factor
# for the excluded volume, the Carnahan-Starling g0 at the cloud's volume fraction (pairs-lfa-cs), and those
# in the 2^3 subcells of each grid cell, nearer partners (pairs-lfa-cs-sub2), or in grid cells listed after
# every push (pairs-lfa-cs-push), and those with each particle paired in turn with the nearest of its cell
# (pairs-lfa-cs-nearest) or the closest two of the cell first (pairs-lfa-cs-closest), and the nearest in turn
# colliding after every fifth push only, over a collision time step of five sub-steps with DSMC's linear
# acceptance (pairs-lfa-cs-nearest-dt5); and CSOP with its
# fictitious partner conditioned on the fluid velocity seen and its rate of change along the path, or the
# fluid's own acceleration there (collisions.fluid_state: csop-acceleration-lfa, csop-fluid-acc-lfa), the
# latter's partner correlated with the particle beyond the fluid's state as the cloud's neighbours of a grid
# cell are (csop-fluid-acc-corr-lfa)
VARIANTS = ("neighbour-lfa", "pairs-lfa", "pairs-lfa-cs", "pairs-lfa-cs-sub2", "pairs-lfa-cs-push",
            "pairs-lfa-cs-nearest", "pairs-lfa-cs-closest", "pairs-lfa-cs-nearest-dt5", "csop-acceleration-lfa",
            "csop-fluid-acc-lfa",
            "csop-fluid-acc-corr-lfa")
#: the variants whose partners are particles of the cloud (the others' are fictitious)
REAL_PARTNER_VARIANTS = ("neighbour-lfa", "pairs-lfa", "pairs-lfa-cs", "pairs-lfa-cs-sub2", "pairs-lfa-cs-push",
                         "pairs-lfa-cs-nearest", "pairs-lfa-cs-closest", "pairs-lfa-cs-nearest-dt5")
ALL_MODELS = MODELS + VARIANTS
# model -> (collision model, frequency algorithm, further stochastic settings), for every model but DPS
MODEL_SETTINGS = {**{m: (*m.split("-"), {}) for m in ALL_MODELS if m.count("-") == 1 and m != "dps"},
                  "pairs-lfa-cs": ("pairs", "lfa", {"g0": "carnahan_starling"}),
                  "pairs-lfa-cs-sub2": ("pairs", "lfa", {"g0": "carnahan_starling", "subcells": 2}),
                  "pairs-lfa-cs-push": ("pairs", "lfa", {"g0": "carnahan_starling", "lists": "push"}),
                  "pairs-lfa-cs-nearest": ("pairs", "lfa", {"g0": "carnahan_starling", "lists": "push",
                                                            "pairing": "nearest"}),
                  "pairs-lfa-cs-closest": ("pairs", "lfa", {"g0": "carnahan_starling", "lists": "push",
                                                            "pairing": "closest"}),
                  "pairs-lfa-cs-nearest-dt5": ("pairs", "lfa", {"g0": "carnahan_starling", "lists": "push",
                                                                   "pairing": "nearest", "collide_every": 5,
                                                                   "acceptance": "linear"}),
                  "csop-acceleration-lfa": ("csop-acceleration", "lfa", {}),
                  "csop-fluid-acc-lfa": ("csop-fluid-acceleration", "lfa", {}),
                  "csop-fluid-acc-corr-lfa": ("csop-fluid-acceleration", "lfa", {"residual_correlation": "cells"})}
# the flow presets a reproduction runs on: the paper's Table 1 with our choices for its unstated forcing
# settings (``hit``), those settings calibrated on the Lagrangian time of the fluid seen (``hit-calibrated``),
# or chosen between the two so that DPS gives Table 3's R_fp (``hit-table3``)
FLOWS = {"paper": "hit", "calibrated": "hit-calibrated", "table3": "hit-table3"}


@dataclass(frozen=True)
class Scale:
    fraction: float          # of the paper's particle counts
    stop_time: float | None  # s
    stop_steps: int | None
    overrides: tuple[str, ...] = ()


SCALES = {
    "full": Scale(1.0, 0.6, None),
    "reduced": Scale(0.2, 0.45, None),
    "smoke": Scale(0.0, None, 40, (
        "numerics.grid_points=16", "output.statistics=4", "output.spectra=8", "output.checkpoint=20",
        "output.progress=10", "output.particle_statistics=4", "output.autocorrelation_window=0.005",
        "output.autocorrelation_points=512", "output.particle_autocorrelation_window=0.005",
        "output.pdf_start_time=0.0", "output.averages_start_time=0.005",
        # the collision models' fluid time scales on the statistics' schedule, from the same autocorrelation
        "numerics.flow_timescales.every=4", "numerics.flow_timescales.autocorrelation_window=0.005",
        "numerics.flow_timescales.autocorrelation_points=512")),
}
SMOKE_COUNT = 400
SMOKE_START_STEP = 5


def build_config(scale: str | Scale = "reduced", cases=tuple(CASES), models=MODELS, r_fp: dict | None = None,
                 name: str | None = None, flow: str = "paper") -> dict:
    """The configuration (a dict for :func:`stocoll.config.load_config`) of a reproduction.

    ``scale``: a name of ``SCALES`` (``'full'``, ``'reduced'``, ``'smoke'``) or a :class:`Scale` of one's own;
    ``cases``: subset of 'I'..'IV'; ``models``: subset of ``ALL_MODELS`` (the paper's ``MODELS``: ``'dps'``,
    ``'sop-lfa'``, ``'sop-gfa'``, ``'csop-lfa'``, ``'csop-gfa'``; and ``VARIANTS``: ``'neighbour-lfa'``,
    ``'pairs-lfa'``, ``'pairs-lfa-cs'`` (the pairs with the Carnahan–Starling ``g0``) and
    ``'pairs-lfa-cs-sub2'`` (those pairs in the ``2^3`` subcells of a grid cell) and ``'pairs-lfa-cs-push'``
    (those of the grid cells with lists made after every push) and ``'pairs-lfa-cs-nearest'`` (those with
    each particle paired in turn with the nearest of its grid cell) and ``'pairs-lfa-cs-closest'`` (the closest
    two of each grid cell first) and ``'pairs-lfa-cs-nearest-dt5'`` (the nearest in turn colliding after
    every fifth push, over five sub-steps, with the acceptance ``min(1, x)``), which take their
    partners from the real particles and so the local ``n_p`` in every
    case, and ``'csop-acceleration-lfa'``, CSOP's partner conditioned on the fluid velocity seen and its rate
    of change along the path, and ``'csop-fluid-acc-lfa'``, on the fluid velocity seen and the fluid's
    own acceleration ``Du/Dt`` there, and ``'csop-fluid-acc-corr-lfa'``, that partner's residual correlated with
    the particle's as the cloud's neighbours in a grid cell are, with the LFA's ``n_p`` as CSOP-LFA's); ``r_fp``: optional constant R_fp per case name ('caseI', ...) for the
    stochastic clouds instead of the on-line estimate; ``flow``: a name of ``FLOWS`` (``'paper'``: the
    ``hit`` preset's forcing, ``'calibrated'``: ``hit-calibrated``'s, ``'table3'``: ``hit-table3``'s).
    """
    from .config import load_config
    from .config.loading import config_to_dict
    from .particles.motion import particle_number

    if isinstance(scale, Scale):
        sc, scale = scale, "custom"
    elif scale in SCALES:
        sc = SCALES[scale]
    else:
        raise ValueError(f"scale {scale!r}: must be one of {', '.join(SCALES)}")
    bad = [c for c in cases if c not in CASES]
    if bad:
        raise ValueError(f"cases {bad}: must be among {', '.join(CASES)}")
    bad = [m for m in models if m not in ALL_MODELS]
    if bad:
        raise ValueError(f"models {bad}: must be among {', '.join(ALL_MODELS)}")
    if flow not in FLOWS:
        raise ValueError(f"flow {flow!r}: must be one of {', '.join(FLOWS)}")
    base = config_to_dict(load_config("cases-dps", list(sc.overrides)))
    if flow != "paper":
        base["forcing"] = config_to_dict(load_config(FLOWS[flow]))["forcing"]
    clouds = []
    for cloud in base["particles"]:
        if cloud.get("tracer"):
            if scale == "smoke":
                cloud["count"] = SMOKE_COUNT
            clouds.append(cloud)
            continue
        if cloud["name"] not in [CASES[c] for c in cases]:
            continue
        n = particle_number(cloud.pop("volume_fraction"), base["box"]["length"], cloud["diameter"])
        cloud["count"] = SMOKE_COUNT if scale == "smoke" else max(1, int(round(sc.fraction * n)))
        dense = cloud["name"] in ("caseI", "caseII")
        for model in models:
            c = {**cloud, "name": f"{cloud['name']}-{model}"}
            if model != "dps":
                kind, freq, extra = MODEL_SETTINGS[model]
                c["collisions"] = kind
                local = dense or kind in ("neighbour", "pairs")  # their partners are local by construction
                c["stochastic"] = {"frequency": freq, "number_density": "local" if local else "global",
                                   "rpp_model": "sommerfeld",
                                   "start_step": SMOKE_START_STEP if scale == "smoke" else 100, **extra}
                if scale == "smoke" and kind not in ("neighbour", "pairs"):  # after 5 steps the particles still move with the fluid
                    c["stochastic"]["covariance"] = "project"
                    # 400 particles in 4096 cells: the local n_p would be noise
                    c["stochastic"]["number_density"] = "global"
                if r_fp:
                    c["stochastic"]["r_fp"] = r_fp[cloud["name"]]
            clouds.append(c)
    base["particles"] = clouds
    base["name"] = name or (f"reproduce-{scale}" + ("" if flow == "paper" else f"-{flow}"))
    base["description"] = (f"The paper's cases {', '.join(cases)} with {', '.join(models)} on one flow, "
                           f"scale '{scale}'" + ("" if flow == "paper" else f", flow '{FLOWS[flow]}'"))
    run = {k: v for k, v in base["run"].items() if k not in ("stop_time", "stop_steps")}
    if sc.stop_time is not None:
        run["stop_time"] = sc.stop_time
    if sc.stop_steps is not None:
        run["stop_steps"] = sc.stop_steps
    base["run"] = run
    return base


def build_two_way_configs(scale: str | Scale = "reduced", cases=tuple(CASES), models=MODELS,
                          flow: str = "paper") -> dict[str, dict]:
    """The two-way coupled variant of a reproduction: one configuration per case and model (name
    ``'caseI-dps'``, ...), each with that cloud two-way coupled and the tracers, since a two-way cloud's flow
    is its own; the same flow settings, times and counts as :func:`build_config` otherwise."""
    out = {}
    for case in cases:
        for model in models:
            cfg = build_config(scale, (case,), (model,), flow=flow,
                               name=f"reproduce-{scale if isinstance(scale, str) else 'custom'}-two-way"
                               + ("" if flow == "paper" else f"-{flow}"))
            for cloud in cfg["particles"]:
                if not cloud.get("tracer"):
                    cloud["coupling"] = "two-way"
            cfg["description"] = (f"The paper's case {case} with {model}, two-way coupled: the cloud in a flow of "
                                  f"its own")
            out[f"{CASES[case]}-{model}"] = cfg
    return out


def split_name(cloud_name: str) -> tuple[str, str] | None:
    """``('caseI', 'csop-lfa')`` from a reproduction cloud name, or None for other clouds."""
    if "-" not in cloud_name:
        return None
    case, model = cloud_name.split("-", 1)
    return (case, model) if case in CASES.values() and model in ALL_MODELS else None
