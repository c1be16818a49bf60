"""CSOP-LFA with ``R_fp`` held at its DPS cloud's value: the paper's way, as a control of the on-line ``R_fp``.

    python scripts/csop_rfp_control.py config MAIN_RUN control.toml [--scale full] [--flow calibrated]
    stocoll run control.toml --output runs/control
    python scripts/csop_rfp_control.py compare MAIN_RUN runs/control

``config`` reads the time-averaged ``R_fp`` of the DPS clouds of cases I and
II from a finished reproduction ``MAIN_RUN`` and writes a configuration of the
same flow with, per case, a CSOP-LFA cloud whose partners are drawn with that
constant ``R_fp`` (``stochastic.r_fp``; named ``caseI-csop-lfa-fixed-rfp``, a
name the report leaves aside) and the ``pairs-lfa`` cloud of the reproduction
(which the report joins to ``MAIN_RUN``'s: the same flow, one run saved).

``compare`` prints, per case, DPS, CSOP-LFA with the on-line ``R_fp`` (both
from ``MAIN_RUN``) and the control: ``q_p^2``, ``R_fp``, ``R_fp^coll``,
``f_c``, mean ``|w|`` and ``R_pp`` of colliding pairs, and the collision
budget terms ``S_fp`` and ``S_p`` with what they predict for ``q_fp`` and
``q_p^2`` (the report's budget table), as differences from DPS.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

CONTROL = "csop-lfa-fixed-rfp"
CASES = ("I", "II")


def _cloud(run: Path, name: str):
    import xarray as xr

    return xr.load_dataset(run / f"particles_{name}.nc", engine="h5netcdf")


def _start(run: Path) -> float:
    from stocoll.config import load_config

    return load_config(run / "config.toml").output.averages_start_time


def dps_r_fp(run: Path) -> dict[str, float]:
    """Time-averaged R_fp of each case's DPS cloud (the report's average, after the averaging start)."""
    from stocoll.report import averages

    start = _start(run)
    return {f"case{c}": averages(_cloud(run, f"case{c}-dps"), start)["r_fp"] for c in CASES}


def build(main_run: Path, scale: str, flow: str) -> dict:
    from stocoll.reproduction import build_config

    r_fp = dps_r_fp(main_run)
    bad = {k: v for k, v in r_fp.items() if not (math.isfinite(v) and 0.0 < v < 1.0)}
    if bad:
        raise SystemExit(f"{main_run}: DPS R_fp {bad} is not in (0, 1): has the run reached its averaging time?")
    cases = tuple(CASES)
    cfg = build_config(scale, cases, ("pairs-lfa",), flow=flow)
    control = build_config(scale, cases, ("csop-lfa",), r_fp=r_fp, flow=flow)["particles"]
    for cloud in control:
        if not cloud.get("tracer"):
            cloud["name"] = cloud["name"].replace("csop-lfa", CONTROL)
            cfg["particles"].append(cloud)
    cfg["description"] += (", and CSOP-LFA with R_fp held at the DPS value ("
                           + ", ".join(f"{k} {v:.4f}" for k, v in r_fp.items()) + f", from {main_run})")
    return cfg


def _row(a: dict) -> dict:
    tau, eta = a.get("tau_fp_f", math.nan), a.get("eta_r", math.nan)
    return {"q_p^2": a["q_p2"], "R_fp": a["r_fp"], "R_fp^coll": a.get("r_fp_coll", math.nan),
            "f_c": a.get("collision_frequency", math.nan), "|w|": a.get("mean_relative_velocity", math.nan),
            "R_pp": a.get("r_pp", math.nan), "q_fp": a["q_fp"],
            "S_fp": a.get("collision_source_qfp", math.nan), "S_p": a.get("collision_source_qp2", math.nan),
            "S_fp tau_eff": a.get("collision_source_qfp", math.nan) * tau * eta / (1 + eta),
            "S_p tau/2": a.get("collision_source_qp2", math.nan) * tau / 2}


def _percent(x: float, ref: float) -> str:
    return f"{100 * (x / ref - 1):+.1f}" if math.isfinite(x) and math.isfinite(ref) and ref != 0 else "–"


def compare(main_run: Path, control_run: Path) -> str:
    from stocoll.report import averages

    start = _start(main_run)
    if _start(control_run) != start:
        raise SystemExit(f"{main_run} and {control_run} average from different times")
    lines = []
    for c in CASES:
        rows = {m: _row(averages(_cloud(run, f"case{c}-{m}"), start))
                for m, run in (("dps", main_run), ("csop-lfa", main_run), (CONTROL, control_run))}
        d = rows["dps"]
        lines += [f"\ncase {c}: values, and [%] from DPS for q_p^2, R_fp, R_fp^coll, f_c, |w|, R_pp\n",
                  "| cloud | q_p^2 | R_fp | R_fp^coll | f_c [1/s] | mean |w| | R_pp coll | S_fp [m^2/s^3] | "
                  "S_fp tau_eff | S_p [m^2/s^3] | S_p tau/2 |", "|---" * 11 + "|"]
        for m, r in rows.items():
            cells = [f"{r[k]:.4g}" + ("" if m == "dps" else f" ({_percent(r[k], d[k])})")
                     for k in ("q_p^2", "R_fp", "R_fp^coll", "f_c", "|w|", "R_pp")]
            cells += [f"{r[k]:+.4g}" for k in ("S_fp", "S_fp tau_eff", "S_p", "S_p tau/2")]
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
        # what the budgets say about the CSOP-LFA cloud's excess: the q_fp and q_p^2 moved by the collision
        # sources beyond DPS's own, against the measured difference from DPS
        for m in ("csop-lfa", CONTROL):
            r = rows[m]
            lines.append(f"\n{m}: q_fp - DPS {r['q_fp'] - d['q_fp']:+.4g}, of which S_fp tau_eff - DPS's "
                         f"{r['S_fp tau_eff'] - d['S_fp tau_eff']:+.4g}; q_p^2 - DPS {r['q_p^2'] - d['q_p^2']:+.4g}, "
                         f"budget (S_p tau/2 + half the q_fp difference) "
                         f"{r['S_p tau/2'] - d['S_p tau/2'] + (r['q_fp'] - d['q_fp']) / 2:+.4g}")
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="what", required=True)
    c = sub.add_parser("config", help="write the control run's configuration")
    c.add_argument("main_run", type=Path)
    c.add_argument("output", type=Path)
    c.add_argument("--scale", default="full")
    c.add_argument("--flow", default="calibrated")
    p = sub.add_parser("compare", help="the control against DPS and the on-line CSOP-LFA")
    p.add_argument("main_run", type=Path)
    p.add_argument("control_run", type=Path)
    a = ap.parse_args(argv)
    if a.what == "config":
        import tomli_w

        from stocoll.config import load_config

        cfg = build(a.main_run, a.scale, a.flow)
        load_config(cfg)  # the checks before anything is written
        if a.output.exists():
            raise SystemExit(f"{a.output} exists; not overwritten")
        a.output.write_text(tomli_w.dumps(cfg))
        print(f"wrote {a.output}: {len(cfg['particles'])} clouds")
    else:
        print(compare(a.main_run, a.control_run))


if __name__ == "__main__":
    main()
