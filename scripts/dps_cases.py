"""LES–DPS of the paper's cases: our numbers beside Table 3 and Eqs. 45, 49, 55.

    python scripts/dps_cases.py RUN_DIR [--out docs/validation]

RUN_DIR is a finished run of the ``cases-dps`` preset (or of a subset of its
clouds). Averages over ``t >= averages_start_time``; running quantities
(``R_fp^coll``, ``R_pp``, mean ``|w|`` and angle) at their final value. Writes
``dps_cases.csv`` and ``dps_cases.png`` (PDFs of ``|w|`` and of the collision
angle of colliding pairs, Figs. 11–12 analogues).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np
import xarray as xr

TABLE3 = {"caseI": (0.82, 0.77), "caseII": (0.74, 0.69), "caseIII": (0.61, 0.56), "caseIV": (0.46, 0.42)}


def write_csv(rows: list[dict], path: Path) -> None:
    """Rows as CSV (floats to 4 significant digits), printed too."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()})
    print(path.read_text())


def main(argv=None):
    from stocoll.config import load_config

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--out", type=Path, default=Path("docs/validation"))
    args = ap.parse_args(argv)
    cfg = load_config(args.run_dir / "config.toml")
    start = cfg.output.averages_start_time
    rows, data = [], {}
    for cc in cfg.particles:
        if cc.collisions != "dps":
            continue
        ds = xr.load_dataset(args.run_dir / f"particles_{cc.name}.nc")
        data[cc.name] = ds
        s = ds.where(ds.time >= start, drop=True)
        mean = lambda k: float(np.nanmean(s[k].values))  # noqa: E731
        last = lambda k: float(ds[k].values[-1])  # noqa: E731
        rfp, rfpc = TABLE3.get(cc.name, (np.nan, np.nan))
        rows.append({
            "case": cc.name, "particles": ds.attrs["particles"], "samples": s.sizes["time"],
            "St_t": mean("st_t"), "R_fp": mean("r_fp"), "R_fp Table 3": rfp,
            "R_fp^coll": last("r_fp_coll"), "R_fp^coll Table 3": rfpc,
            "q_fp/(2 q_f@p^2)": mean("qfp_ratio"), "Eq. 49": mean("qfp_ratio_theory"),
            "f_c [1/s]": mean("collision_frequency"), "Eq. 45 g0=1 [1/s]": mean("collision_frequency_eq45"),
            "Eq. 45 CS g0 [1/s]": mean("collision_frequency_eq45_cs"), "Eq. 42 [1/s]": mean("collision_frequency_eq42"),
            "f_c normalised": mean("collision_frequency_normalised"), "Eq. 55": mean("collision_frequency_eq55"),
            "mean |w| [m/s]": last("mean_relative_velocity"), "mean angle [rad]": last("mean_collision_angle"),
            "R_pp (colliding)": last("r_pp"), "collisions": int(last("collisions_total")),
            "max overlap [d_p]": float(np.nanmax(ds["max_overlap"].values)),
            "q_p^2": mean("q_p2"), "q_fp/2": mean("qp2_theory"),
        })
    write_csv(rows, args.out / "dps_cases.csv")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for name, ds in data.items():
        axes[0].plot(ds["w_bin"], ds["pdf_relative_velocity"], label=name)
        axes[1].plot(ds["angle_bin"], ds["pdf_collision_angle"], label=name)
    axes[0].set(xlabel=r"$|w| = |v_1 - v_2|$ [m/s]", ylabel="PDF", title="relative velocity of colliding pairs (Fig. 11)")
    axes[1].set(xlabel=r"angle between $v_1$ and $v_2$ [rad]", ylabel="PDF", title="collision angle (Fig. 12)")
    for ax in axes:
        ax.legend()
    fig.savefig(args.out / "dps_cases.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
