"""The paper's forced flow beside its Table 1, from a finished run of the ``hit`` preset.

    stocoll run hit --set run.stop_time=2.0 --output /tmp/hit-2s
    python scripts/hit_table1.py /tmp/hit-2s [--out docs/validation]

Writes ``hit_table1.csv`` (our time averages after the preset's
``averages_start_time`` with their standard deviations, beside Table 1),
``hit_spectrum.png`` (time-averaged E(kappa) with the forcing band and a
-5/3 line), ``hit_history.png`` (q_f^2, energy budget) and
``hit_autocorrelation.png`` (R_E(tau) and T_E).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from stocoll.config import load_config
from stocoll.io import open_statistics

TABLE1 = {  # paper Table 1 and Sect. 4
    "q_f2": 0.135,
    "re_lambda": 40.5,
    "re_l": 150.0,
    "eulerian_integral_time": 0.026,
    "tau_eta": 0.0157,  # labelled "Kolmogorov time scale" in Table 1
    "taylor_time": 0.0157,  # ... but close to our Taylor time, see docs/fluid.md
}

ROWS = [
    ("q_f2", "turbulence kinetic energy q_f^2", "m^2/s^2"),
    ("u_rms", "rms velocity u'", "m/s"),
    ("re_lambda", "Taylor Reynolds number Re_lambda (resolved lambda)", "-"),
    ("re_l", "turbulent Reynolds number u' L_11 / nu", "-"),
    ("re_l_eps", "turbulent Reynolds number q_f^4 / (nu eps)", "-"),
    ("eulerian_integral_time", "Eulerian integral time T_E", "s"),
    ("tau_eta", "Kolmogorov time (nu/eps)^1/2", "s"),
    ("taylor_time", "Taylor time lambda / u'", "s"),
    ("eta", "Kolmogorov length", "m"),
    ("kmax_eta", "kappa_max eta", "-"),
    ("taylor_microscale", "Taylor microscale lambda", "m"),
    ("integral_length", "integral length L_11", "m"),
    ("eddy_turnover_time", "L_11 / u'", "s"),
    ("eps_res", "resolved dissipation", "m^2/s^3"),
    ("eps_sgs", "sub-grid dissipation", "m^2/s^3"),
    ("injection", "forcing power", "m^2/s^3"),
    ("cfl", "CFL number", "-"),
]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--out", type=Path, default=Path("docs/validation"))
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    cfg = load_config(args.run_dir / "config.toml")
    ds = open_statistics(args.run_dir)
    start = cfg.output.averages_start_time
    steady = ds.where(ds.time >= start, drop=True)
    n = steady.sizes["time"]
    with open(args.out / "hit_table1.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["quantity", "unit", "stocoll mean", "stocoll std", "paper Table 1"])
        for key, label, unit in ROWS:
            v = steady[key].values if key in steady else (steady["taylor_microscale"] / steady["u_rms"]).values
            if key == "eulerian_integral_time":  # a running estimate: its final value uses all the samples
                w.writerow([label + " (final running estimate)", unit, f"{v[-1]:.4g}", "", TABLE1[key]])
                continue
            w.writerow([label, unit, f"{np.mean(v):.4g}", f"{np.std(v):.2g}", TABLE1.get(key, "")])
    print(open(args.out / "hit_table1.csv").read())
    print(f"averaged over t >= {start} s: {n} samples, t_end = {float(ds.time[-1]):.4g} s")
    plots(ds, steady, cfg, args.out)


def plots(ds, steady, cfg, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = ds["kappa"].values
    st = ds["spectrum_time"].values
    spec = ds["energy_spectrum"].values[st >= cfg.output.averages_start_time]
    mean = spec.mean(axis=0)
    fig, ax = plt.subplots(figsize=(6.4, 4.6), constrained_layout=True)
    ax.loglog(k[1:], mean[1:], "o-", ms=3, label=f"stocoll 64$^3$ LES, mean of {spec.shape[0]} spectra")
    j = np.argmin(abs(k - 600))
    ax.loglog(k[4:], mean[j] * (k[4:] / k[j]) ** (-5 / 3), "k--", lw=1, label=r"$\kappa^{-5/3}$")
    ax.axvspan(cfg.forcing.kappa_min, cfg.forcing.kappa_max, color="C1", alpha=0.15, label="forcing band")
    ax.set(xlabel=r"$\kappa$ [1/m]", ylabel=r"$E(\kappa)$ [m$^3$/s$^2$]",
           title="energy spectrum, paper's forced flow")
    ax.legend()
    fig.savefig(out / "hit_spectrum.png", dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    t = ds["time"].values
    axes[0].plot(t, ds["q_f2"].values, label="stocoll")
    axes[0].axhline(0.135, color="k", ls="--", lw=1, label="target 0.135")
    axes[0].axvline(cfg.output.averages_start_time, color="0.5", ls=":", label="averages from")
    axes[0].set(xlabel="t [s]", ylabel=r"$q_f^2$ [m$^2$/s$^2$]", title="turbulence kinetic energy")
    axes[0].legend()
    for key, lab in (("injection", "forcing power"), ("eps", r"$\varepsilon_{res} + \varepsilon_{sgs}$"),
                     ("eps_res", r"$\varepsilon_{res}$"), ("eps_sgs", r"$\varepsilon_{sgs}$")):
        axes[1].plot(t, ds[key].values, label=lab)
    axes[1].set(xlabel="t [s]", ylabel=r"[m$^2$/s$^3$]", title="energy budget")
    axes[1].legend()
    fig.savefig(out / "hit_history.png", dpi=120)
    plt.close(fig)

    if "eulerian_autocorrelation" in ds:
        fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
        tau = ds["lag"].values
        r = ds["eulerian_autocorrelation"].values
        te = float(ds["eulerian_integral_time"].values[-1])
        ax.plot(tau, r, label=r"$R_E(\tau)$, stocoll")
        ax.plot(tau, np.exp(-tau / te), "k:", label=rf"$\exp(-\tau/T_E)$, $T_E$ = {te * 1e3:.1f} ms")
        ax.axvline(0.026, color="C3", ls="--", lw=1, label="paper $T_E$ = 26 ms")
        ax.set(xlabel=r"$\tau$ [s]", ylabel=r"$R_E$", title="Eulerian temporal autocorrelation")
        ax.legend()
        fig.savefig(out / "hit_autocorrelation.png", dpi=120)
        plt.close(fig)


if __name__ == "__main__":
    main()
