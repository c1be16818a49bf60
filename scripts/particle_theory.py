"""The paper's four cases without collisions against Eqs. 49 and 50 and Table 3.

    python scripts/particle_theory.py [--count 100000] [--stop-time 1.0] [--run-dir /tmp/cases]
    python scripts/particle_theory.py --from-run /tmp/cases       # tables and figures only

Runs the ``cases`` preset (all four clouds and tracers on one forced 64^3
flow; one-way coupling, so the particle count changes only the sampling
noise) with ``--count`` particles per case, then writes to ``docs/validation``:

- ``particles_theory.csv``: per case, time averages after ``averages_start_time``
  of ``St_t``, ``tau_fp^F``, ``tau_f@p^t``, ``eta_r``, ``R_fp`` (beside Table 3),
  ``q_fp / (2 q_f@p^2)`` beside ``eta_r / (1 + eta_r)`` (Eq. 49), ``q_p^2``
  beside ``q_fp / 2`` (Eq. 50), with the relative deviations, and the
  standard error of each mean from block averages;
- ``particles_theory.png``: Eq. 49 and Eq. 50 against ``eta_r``;
- ``particles_pdfs.png``: normalised velocity PDFs (Fig. 2 analogue).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np
import xarray as xr

from stocoll.statistics.errors import block_standard_error

TABLE3 = {"caseI": (0.82, 0.77), "caseII": (0.74, 0.69), "caseIII": (0.61, 0.56), "caseIV": (0.46, 0.42)}


def run(count: int, stop_time: float, run_dir: Path) -> None:
    from stocoll.config import load_config, validate
    from stocoll.config.loading import config_to_dict
    from stocoll.simulation import Simulation

    data = config_to_dict(load_config("cases", [f"run.stop_time={stop_time}"]))
    for cloud in data["particles"]:
        if not cloud.get("tracer"):
            cloud.pop("volume_fraction", None)
            cloud["count"] = count
    Simulation(validate(data), run_dir=run_dir).run()


def tables(run_dir: Path, out: Path) -> list[dict]:
    from stocoll.config import load_config

    cfg = load_config(run_dir / "config.toml")
    start = cfg.output.averages_start_time
    rows = []
    for cc in cfg.particles:
        if cc.tracer:
            continue
        ds = xr.load_dataset(run_dir / f"particles_{cc.name}.nc")
        s = ds.where(ds.time >= start, drop=True)
        m = {k: float(s[k].mean()) for k in s.data_vars if s[k].dims == ("time",)}
        e = {k: block_standard_error(s[k].values) for k in ("r_fp", "qfp_ratio", "q_p2", "qp2_theory")}
        final = {k: float(ds[k].values[-1]) for k in ("tau_fatp_t", "st_t", "eta_r", "qfp_ratio_theory")}
        rfp, rfpc = TABLE3[cc.name]
        rows.append({
            "case": cc.name, "particles": ds.attrs["particles"], "rho_p": cc.density,
            "St_t": final["st_t"], "tau_fp_F [s]": m["tau_fp_f"], "tau_f@p^t [s]": final["tau_fatp_t"],
            "eta_r": final["eta_r"], "Re_p": m["re_p"],
            "R_fp": m["r_fp"], "R_fp stderr": e["r_fp"], "R_fp paper DPS (Table 3)": rfp,
            "R_fp theory sqrt(eta_r/(1+eta_r))": np.sqrt(final["qfp_ratio_theory"]),
            "q_fp/(2 q_f@p^2)": m["qfp_ratio"], "stderr": e["qfp_ratio"],
            "eta_r/(1+eta_r) (Eq. 49)": final["qfp_ratio_theory"],
            "Eq. 49 deviation": m["qfp_ratio"] / final["qfp_ratio_theory"] - 1,
            "q_p^2 [m^2/s^2]": m["q_p2"], "q_fp/2 (Eq. 50) [m^2/s^2]": m["qp2_theory"],
            "Eq. 50 deviation": m["q_p2"] / m["qp2_theory"] - 1,
            "q_f@p^2 [m^2/s^2]": m["q_fatp2"],
        })
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "particles_theory.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()})
    tr = xr.load_dataset(run_dir / "particles_tracers.nc")
    print(f"T_L (tracers, final running estimate) = {float(tr['tau_fatp_t'].values[-1]):.4g} s")
    return rows


def figures(run_dir: Path, rows: list[dict], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    eta = np.logspace(-1.3, 1.3, 200)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.3), constrained_layout=True)
    ax = axes[0]
    ax.semilogx(eta, eta / (1 + eta), "k-", label=r"Eq. 49: $\eta_r/(1+\eta_r)$")
    for r in rows:
        ax.errorbar(r["eta_r"], r["q_fp/(2 q_f@p^2)"], yerr=2 * r["stderr"], fmt="o", label=r["case"])
    ax.set(xlabel=r"$\eta_r = \tau^t_{f@p} / \tau^F_{fp}$", ylabel=r"$q_{fp} / (2 q^2_{f@p})$",
           title="fluid-particle covariance (Eq. 49)")
    ax.legend()
    ax = axes[1]
    for r in rows:
        ax.plot(r["q_fp/2 (Eq. 50) [m^2/s^2]"], r["q_p^2 [m^2/s^2]"], "o", label=r["case"])
    lim = [0, 0.14]
    ax.plot(lim, lim, "k-", label=r"Eq. 50: $q_p^2 = q_{fp}/2$")
    ax.set(xlabel=r"$q_{fp}/2$ [m$^2$/s$^2$]", ylabel=r"$q_p^2$ [m$^2$/s$^2$]", title="particle kinetic energy (Eq. 50)",
           xlim=lim, ylim=lim)
    ax.legend()
    fig.savefig(out / "particles_theory.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4.3), constrained_layout=True)
    for name in [r["case"] for r in rows]:
        ds = xr.load_dataset(run_dir / f"particles_{name}.nc")
        ax.semilogy(ds["component_bin"], ds["pdf_v"], label=f"{name}: particles")
    ds = xr.load_dataset(run_dir / f"particles_{rows[0]['case']}.nc")
    ax.semilogy(ds["component_bin"], ds["pdf_uf"], "k--", label="fluid seen (case I)")
    z = ds["component_bin"].values
    ax.semilogy(z, np.exp(-z**2 / 2) / np.sqrt(2 * np.pi), "k:", label="Gaussian")
    ax.set(xlabel=r"$v_i / \sigma$", ylabel="PDF", title="velocity components (Fig. 2 analogue)", ylim=(1e-5, 1))
    ax.legend(fontsize=8)
    fig.savefig(out / "particles_pdfs.png", dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=100_000)
    ap.add_argument("--stop-time", type=float, default=1.0)
    ap.add_argument("--run-dir", type=Path, default=Path("/tmp/stocoll-cases"))
    ap.add_argument("--from-run", type=Path)
    ap.add_argument("--out", type=Path, default=Path("docs/validation"))
    args = ap.parse_args(argv)
    run_dir = args.from_run
    if run_dir is None:
        run_dir = args.run_dir
        run(args.count, args.stop_time, run_dir)
    rows = tables(run_dir, args.out)
    print(open(args.out / "particles_theory.csv").read())
    figures(run_dir, rows, args.out)


if __name__ == "__main__":
    main()
