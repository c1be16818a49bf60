"""Taylor–Green vortex at Re = 1600 against the 512^3 spectral reference.

    python scripts/validate_tgv.py --grids 64 128 [--out docs/validation]

Runs the ``tgv`` preset (DNS, no forcing) at each grid to t = 20 and writes

- ``tgv_re1600_N<n>.csv``: t, kinetic energy E, dissipation eps = 2 nu Omega;
- ``tgv_re1600_errors.csv``: the errors against the reference;
- ``tgv_re1600.png``: E(t) and eps(t) beside the reference.

Errors (all in the reference's units, V0 = 1, L = 1 with the box 2 pi):
``E_max_rel`` = max |E - E_ref| / E_ref(0); ``eps_max_rel`` = max |eps - eps_ref| /
max(eps_ref); ``eps_peak`` and ``t_peak`` the dissipation peak and its time
(reference: 0.012858 at t = 8.97).
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np

from stocoll.simulation import Simulation
from stocoll.validation import load_tgv_reference, tgv_config


def run_tgv(n: int, stop_time: float = 20.0, dt: float = 0.01, every: int = 10) -> dict[str, np.ndarray]:
    sim = Simulation(tgv_config(grid_points=n, stop_time=stop_time, time_step=dt, statistics_every=every,
                                **{"output.autocorrelation": 0}), write=False)
    t0 = time.perf_counter()
    sim.run(progress=False)
    wall = time.perf_counter() - t0
    s = sim.series
    return {"t": np.asarray(s.time), "energy": s.column("q_f2"), "dissipation": s.column("eps_res"), "wall": wall}


def tgv_errors(run: dict, ref: dict) -> dict[str, float]:
    t = run["t"]
    e_ref = np.interp(t, ref["t"], ref["energy"])
    d_ref = np.interp(t, ref["t"], ref["dissipation"])
    k = int(np.argmax(run["dissipation"]))
    return {
        "E_max_rel": float(np.max(np.abs(run["energy"] - e_ref)) / ref["energy"][0]),
        "eps_max_rel": float(np.max(np.abs(run["dissipation"] - d_ref)) / ref["dissipation"].max()),
        "eps_peak": float(run["dissipation"][k]),
        "t_peak": float(t[k]),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--grids", type=int, nargs="+", default=[64, 128])
    ap.add_argument("--stop-time", type=float, default=20.0)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--out", type=Path, default=Path("docs/validation"))
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    ref = load_tgv_reference()
    rows, runs = [], {}
    for n in args.grids:
        r = run_tgv(n, args.stop_time, args.dt)
        runs[n] = r
        err = tgv_errors(r, ref)
        rows.append({"grid": n, "dt": args.dt, "wall_seconds": round(r["wall"], 1), **err})
        print(f"{n}^3: " + ", ".join(f"{k} = {v:.4g}" for k, v in rows[-1].items() if k != "grid"), flush=True)
        with open(args.out / f"tgv_re1600_N{n}.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["t", "energy", "dissipation"])
            for row in zip(r["t"], r["energy"], r["dissipation"]):
                w.writerow([f"{x:.6g}" for x in row])
    with open(args.out / "tgv_re1600_errors.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    plot(runs, ref, args.out / "tgv_re1600.png")


def plot(runs: dict, ref: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    axes[0].plot(ref["t"], ref["energy"], "k-", lw=2.5, alpha=0.5, label="512$^3$ spectral reference")
    axes[1].plot(ref["t"], ref["dissipation"], "k-", lw=2.5, alpha=0.5, label="512$^3$ spectral reference")
    for n, r in runs.items():
        axes[0].plot(r["t"], r["energy"], label=f"stocoll {n}$^3$")
        axes[1].plot(r["t"], r["dissipation"], label=f"stocoll {n}$^3$")
    axes[0].set(xlabel="t [L/V$_0$]", ylabel="kinetic energy E [V$_0^2$]", title="Taylor–Green vortex, Re = 1600")
    axes[1].set(xlabel="t [L/V$_0$]", ylabel=r"dissipation $\varepsilon = 2\nu\Omega$ [V$_0^3$/L]",
                title="dissipation rate")
    for ax in axes:
        ax.legend()
        ax.grid(alpha=0.3)
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
