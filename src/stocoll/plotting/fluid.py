"""Figures of the flow (``fluid_history.png``, ``spectrum.png``) and of the particles (``particles.png``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io import open_statistics
from .style import pyplot


def plot_fluid(run_dir: Path, out: Path) -> list[Path]:
    """``fluid_history.png`` and ``spectrum.png`` from ``<run_dir>/statistics.nc`` into ``out``."""
    ds = open_statistics(run_dir)
    plt = pyplot()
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


def plot_particles(run_dir: Path, out: Path) -> list[Path]:
    """``particles.png``: per cloud, energies and R_fp over time, and the velocity PDFs."""
    import xarray as xr

    files = sorted(run_dir.glob("particles_*.nc"))
    if not files:
        return []
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    for i, f in enumerate(files):
        ds = xr.load_dataset(f, engine="h5netcdf")
        name = ds.attrs.get("cloud", f.stem)
        col = f"C{i}"
        t = ds["time"].values
        axes[0].plot(t, ds["q_p2"].values, color=col, label=f"{name}: $q_p^2$")
        axes[0].plot(t, ds["qp2_theory"].values, color=col, ls=":", label=f"{name}: $q_{{fp}}/2$ (Eq. 50)")
        axes[1].plot(t, ds["r_fp"].values, color=col, label=name)
        if ds["pdf_v"].values.any():
            axes[2].semilogy(ds["component_bin"].values, ds["pdf_v"].values, color=col, label=name)
    z = np.linspace(-5, 5, 200)
    axes[2].semilogy(z, np.exp(-z**2 / 2) / np.sqrt(2 * np.pi), "k:", label="Gaussian")
    axes[0].set(xlabel="t [s]", ylabel="[m$^2$/s$^2$]", title="particle kinetic energy")
    axes[1].set(xlabel="t [s]", ylabel="$R_{fp}$", title="fluid-particle correlation (Eq. 21)")
    axes[2].set(xlabel=r"$v_i/\sigma$", ylabel="PDF", title="particle velocity components", ylim=(1e-5, 1))
    many = len(files) > 6  # a reproduction has 21 clouds: one compact legend
    for ax in axes if not many else axes[1:2]:
        ax.legend(fontsize=7 if not many else 5, ncol=1 if not many else 2)
    p = out / "particles.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return [p]
