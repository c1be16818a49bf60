"""Settling of inertial particles in the paper's turbulence against still fluid (one-way, Stokes drag).

    python scripts/settling_hit.py [--taus 0.0025 0.005 0.01 0.02 0.04] [--stop-time 0.5] [--out DIR]

One run of the paper's flow (64^3 LES, triggered forcing) with gravity ``g = 9.81 m/s^2`` along ``-z``
carries one cloud per response time ``tau_p`` (20 000 spheres of 1000 kg/m^3 each, Stokes drag, tricubic;
the still-fluid terminal velocity is ``v_t = tau_p g (1 - rho_f/rho_p)`` exactly). Averages over t >= 0.2 s.
Prints and writes ``docs/validation/settling_hit.csv``: per cloud ``tau_p``, ``tau_p/T_E``, ``v_t``,
the mean settling velocity ``<v_s> = <u_z> - <v_z>``, the enhancement ``(<v_s> - v_t)`` in units of ``u'``
and of ``v_t``, and the mean fluid velocity seen along gravity (preferential sweeping: negative).
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

RHO_F, MU_F, RHO_P, G = 1.17, 1.72e-5, 1000.0, 9.81


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--taus", type=float, nargs="+", default=[0.0025, 0.005, 0.01, 0.02, 0.04])
    ap.add_argument("--count", type=int, default=20000)
    ap.add_argument("--average-from", type=float, default=0.2, help="averages over t >= this [s]")
    ap.add_argument("--stop-time", type=float, default=0.5)
    ap.add_argument("--out", type=Path, default=Path("runs/settling_hit"))
    ap.add_argument("--csv", type=Path, default=Path("docs/validation/settling_hit.csv"))
    args = ap.parse_args(argv)
    from stocoll.config import config_to_dict, load_config, validate
    from stocoll.simulation import Simulation

    d = config_to_dict(load_config("hit", [f"run.stop_time={args.stop_time}", "output.checkpoint=0",
                                           f"output.averages_start_time={args.average_from}", "output.snapshots=0",
                                           f"fluid.gravity=[0, 0, {-G}]"]))
    d["particles"] = []
    for k, tau in enumerate(args.taus):
        diameter = math.sqrt(18 * MU_F * tau / RHO_P)
        d["particles"].append({"name": f"tau{k}", "diameter": diameter, "density": RHO_P, "count": args.count,
                               "drag": "stokes", "seed": 10 + k})
    sim = Simulation(validate(d), run_dir=args.out, overwrite=True)
    s = sim.run(progress=False)
    a = s["averages"]
    urms = a["u_rms"]
    rows = []
    for k, tau in enumerate(args.taus):
        c = s["particles"][f"tau{k}"]
        v_t = tau * G * (1 - RHO_F / RHO_P)
        v_s = a["mean_u_z"] - c["mean_v_z"]
        rows.append({"tau_p_s": tau, "tau_p_over_T_E": tau / a.get("eulerian_integral_time", math.nan), "v_t": v_t,
                     "v_t_over_u_rms": v_t / urms, "settling_velocity": v_s,
                     "enhancement_over_u_rms": (v_s - v_t) / urms, "enhancement_over_v_t": (v_s - v_t) / v_t,
                     "mean_uf_z": c["mean_uf_z"], "u_rms": urms})
    args.csv.parent.mkdir(parents=True, exist_ok=True)
    with args.csv.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    for r in rows:
        print(", ".join(f"{k} {v:.4g}" for k, v in r.items()))


if __name__ == "__main__":
    main()
