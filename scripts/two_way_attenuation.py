"""Attenuation of the paper's turbulence by case-I particles, two-way coupled, at a fixed injected power.

    python scripts/two_way_attenuation.py [--loadings 0 0.24 0.47 0.94] [--stop-time 0.4] [--out DIR]

The paper's flow (64^3 LES, Smagorinsky) driven by the ``power`` forcing (2.25 m^2/s^3, the triggered flow's
dissipation, into its band 170..550 1/m), so that the kinetic energy is free to fall when the particles take
energy; case-I spheres (656 um, 25 kg/m^3, Schiller–Naumann, tricubic, no collisions) two-way coupled at
mass loadings ``phi = N m_p / (rho_f L^3)`` (0.94 is case I's own volume fraction 0.044). Averages over
t >= 0.2 s (about 7 T_E). Prints and writes ``docs/validation/two_way_attenuation.csv``: per loading
``q_f^2``, its ratio to the unladen flow, the fluid's and the drag's dissipation, the energy budget's
residual, ``tau_f@p^t`` and the particles' ``q_p^2``, ``q_fp``; and the prediction of the equilibrium model
of docs/validation/coupling.md (``(q/q0)^(3/2) + 2 phi q0 / (tau_p (1 + eta_r) P) (q/q0) = 1``).
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

from scipy.optimize import brentq

RHO_F, MU_F, L = 1.17, 1.72e-5, 0.128
D, RHO_P = 6.56e-4, 25.0


def run_one(loading: float, stop_time: float, out: Path, average_from: float = 0.2) -> dict:
    from stocoll.config import config_to_dict, load_config, validate
    from stocoll.simulation import Simulation

    d = config_to_dict(load_config("hit", [f"run.stop_time={stop_time}", "forcing.scheme='power'",
                                           "output.checkpoint=0", f"output.averages_start_time={average_from}",
                                           "output.snapshots=0"]))
    m_p = RHO_P * math.pi * D**3 / 6
    count = int(round(loading * RHO_F * L**3 / m_p))
    if count:
        d["particles"] = [{"name": "caseI", "diameter": D, "density": RHO_P, "count": count,
                           "coupling": "two-way"}]
    sim = Simulation(validate(d), run_dir=out / f"phi{loading:g}", overwrite=True)
    s = sim.run(progress=False)
    a = s["averages"]
    row = {"mass_loading": loading, "count": count, "q_f2": a["q_f2"], "eps_fluid": a["eps"],
           "coupling_power": a.get("coupling_power", 0.0), "injection": a["injection"],
           "T_E_s": a.get("eulerian_integral_time", math.nan), "re_lambda": a["re_lambda"]}
    row["budget_residual"] = ((row["injection"] - row["eps_fluid"] + row["coupling_power"]) / row["injection"]
                              if row["injection"] else math.nan)
    if count:
        c = s["particles"]["caseI"]
        row.update(q_p2=c["q_p2"], q_fp=c["q_fp"], tau_fatp_t_s=c["tau_fatp_t"], tau_fp_f_s=c["tau_fp_f"],
                   eta_r=c["eta_r"])
    return row


def predicted_ratio(loading: float, q0: float, power: float, tau_p: float, eta_r: float) -> float:
    """``q/q0`` from ``P = eps(q) + drag(q)``, ``eps ~ q^(3/2)``, drag ``2 phi q / (tau_p (1 + eta_r))``."""
    a = 2.0 * loading * q0 / (tau_p * (1.0 + eta_r) * power)
    return brentq(lambda r: r**1.5 + a * r - 1.0, 0.0, 1.0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--loadings", type=float, nargs="+", default=[0.0, 0.24, 0.47, 0.94])
    ap.add_argument("--average-from", type=float, default=0.2, help="averages over t >= this [s]")
    ap.add_argument("--stop-time", type=float, default=0.4)
    ap.add_argument("--out", type=Path, default=Path("runs/two_way_attenuation"))
    ap.add_argument("--csv", type=Path, default=Path("docs/validation/two_way_attenuation.csv"))
    args = ap.parse_args(argv)
    rows = [run_one(phi, args.stop_time, args.out, args.average_from) for phi in args.loadings]
    q0 = rows[0]["q_f2"]
    for r in rows:
        r["q_ratio"] = r["q_f2"] / q0
        if r["count"]:
            r["q_ratio_model"] = predicted_ratio(r["mass_loading"], q0, r["injection"], r["tau_fp_f_s"],
                                                 r["eta_r"])
    keys = sorted({k for r in rows for k in r}, key=lambda k: list(rows[-1]).index(k) if k in rows[-1] else 0)
    args.csv.parent.mkdir(parents=True, exist_ok=True)
    with args.csv.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    for r in rows:
        print(", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in r.items()))


if __name__ == "__main__":
    main()
