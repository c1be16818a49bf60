"""Summary figures of a run, from its ``statistics.nc`` alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_run(run_dir: str | Path) -> list[Path]:
    """Draw ``fluid_history.png`` and ``spectrum.png`` into ``<run_dir>/figures``; return their paths."""
    from ..io import open_statistics

    run_dir = Path(run_dir)
    ds = open_statistics(run_dir)
    plt = _mpl()
    out = run_dir / "figures"
    out.mkdir(exist_ok=True)
    paths = []

    fig, axes = plt.subplots(2, 2, figsize=(10, 7), constrained_layout=True)
    t = ds["time"].values
    ax = axes[0, 0]
    ax.plot(t, ds["q_f2"].values, label="$q_f^2$")
    ax.set(xlabel="t [s]", ylabel="$q_f^2$ [m$^2$/s$^2$]", title="turbulence kinetic energy")
    ax = axes[0, 1]
    for k, lab in (("eps_res", r"$\varepsilon_{res}$"), ("eps_sgs", r"$\varepsilon_{sgs}$"),
                   ("injection", "injection")):
        ax.plot(t, ds[k].values, label=lab)
    ax.set(xlabel="t [s]", ylabel="[m$^2$/s$^3$]", title="energy budget")
    ax.legend()
    ax = axes[1, 0]
    ax.plot(t, ds["re_lambda"].values, label=r"$Re_\lambda$")
    ax.plot(t, ds["re_l"].values, label="$Re_L = u' L_{11}/\\nu$")
    ax.set(xlabel="t [s]", ylabel="Reynolds number", title="Reynolds numbers")
    ax.legend()
    ax = axes[1, 1]
    ax.plot(t, ds["cfl"].values, label="CFL")
    ax.set(xlabel="t [s]", ylabel="CFL", title="CFL number")
    p = out / "fluid_history.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)

    if ds.sizes.get("spectrum_time", 0):
        fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
        k = ds["kappa"].values
        spec = ds["energy_spectrum"].values
        n = spec.shape[0]
        for i in np.unique(np.linspace(0, n - 1, min(n, 6)).astype(int)):
            ax.loglog(k[1:], spec[i, 1:], label=f"t = {ds['spectrum_time'].values[i]:.3g} s",
                      alpha=0.4 + 0.6 * (i + 1) / n)
        kk = k[1:]
        ref = spec[-1, 1:]
        j = max(1, len(kk) // 3)
        ax.loglog(kk, ref[j] * (kk / kk[j]) ** (-5 / 3), "k--", lw=1, label=r"$\kappa^{-5/3}$")
        ax.set(xlabel=r"$\kappa$ [1/m]", ylabel=r"$E(\kappa)$ [m$^3$/s$^2$]", title="energy spectrum")
        ax.set_ylim(bottom=max(ref[ref > 0].min() * 0.1, 1e-12) if (ref > 0).any() else None)
        ax.legend(fontsize=8)
        p = out / "spectrum.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths
