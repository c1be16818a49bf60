"""``collisions.png``: the collision statistics of every colliding cloud of a run, from its saved output."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .style import pyplot


def plot_collisions(run_dir: Path, out: Path) -> list[Path]:
    """Collision frequency over time beside Eq. 45, PDFs of ``|w|``, of the collision angle, of the colliding
    particles' slip (Fig. 8), of ``(b/d_p)^2``, and the impact points of the first cloud (Fig. 4)."""
    import xarray as xr

    sets = []
    for f in sorted(Path(run_dir).glob("particles_*.nc")):
        ds = xr.load_dataset(f, engine="h5netcdf")
        if "collision_frequency" in ds:
            sets.append((ds.attrs.get("cloud", f.stem), ds))
    if not sets:
        return []
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(15, 8), constrained_layout=True)
    ax = axes.ravel()
    for i, (name, ds) in enumerate(sets):
        col = f"C{i}"
        model = ds.attrs.get("collisions", "") + ("-" + ds.attrs["stochastic_frequency"]
                                                  if "stochastic_frequency" in ds.attrs else "")
        label = name if model in name else f"{name} ({model})"
        ax[0].plot(ds.time, ds.collision_frequency, color=col, label=label)
        ax[0].plot(ds.time, ds.collision_frequency_eq45, color=col, ls=":", lw=1)
        ax[1].plot(ds.w_bin, ds.pdf_relative_velocity, color=col, label=label)
        ax[2].plot(ds.angle_bin, ds.pdf_collision_angle, color=col, label=label)
        ax[3].plot(ds.coll_slip_bin, ds.pdf_collision_slip_1, color=col, label=f"{name}: particle 1")
        ax[3].plot(ds.coll_slip_bin, ds.pdf_collision_slip_2, color=col, ls="--", label=f"{name}: particle 2 / partner")
        ax[4].step(ds.b2_bin, ds.pdf_impact_b2, where="mid", color=col, label=label)
    ax[4].axhline(1.0, color="k", ls=":", lw=1, label="uniform impact points")
    name, ds = sets[0]
    h = ds.impact_points.values
    e = ds.impact_bin.values
    if h.sum() > 0:
        im = ax[5].pcolormesh(e, ds.impact_bin_2.values, h.T / h.sum(), shading="nearest", cmap="viridis")
        fig.colorbar(im, ax=ax[5], label="fraction of collisions")
    th = np.linspace(0, 2 * np.pi, 200)
    ax[5].plot(np.cos(th), np.sin(th), "w-", lw=1)
    ax[5].set_aspect("equal")
    ax[0].set(xlabel="t [s]", ylabel="$f_c$ [1/s]", title="collision frequency per particle (dotted: Eq. 45, g0 = 1)")
    ax[1].set(xlabel="$|w| = |v_1 - v_2|$ [m/s]", ylabel="PDF [s/m]", title="relative velocity (Fig. 11)", xlim=(0, 2))
    ax[2].set(xlabel="angle between $v_1$ and $v_2$ [rad]", ylabel="PDF [1/rad]", title="collision angle (Fig. 12)")
    ax[3].set(xlabel="$|v - u_{f@p}|$ [m/s]", ylabel="PDF [s/m]", title="slip of colliding particles (Fig. 8)",
              xlim=(0, 1))
    ax[4].set(xlabel="$(b/d_p)^2$", ylabel="PDF", title="squared impact parameter", ylim=(0, 1.6))
    ax[5].set(xlabel="$b_1/d_p$", ylabel="$b_2/d_p$", title=f"impact points, {name} (Fig. 4)")
    many = len(sets) > 6  # a reproduction has 20 clouds: one legend, beside the plots
    for a in ax[:5] if not many else ax[:1]:
        a.legend(fontsize=7 if not many else 5, ncol=1 if not many else 2)
    p = Path(out) / "collisions.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return [p]
