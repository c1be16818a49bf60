"""The paper's four cases with DPS, SOP-LFA, SOP-GFA, CSOP-LFA and CSOP-GFA side by side on one flow.

    python scripts/stochastic_cases.py run [--fraction 0.25] [--stop-time 0.5] [--cases I II III IV] [--output DIR]
        [--models dps sop-lfa ...] [--r-fp-from RUN_DIR]
    python scripts/stochastic_cases.py analyse RUN_DIR [--out docs/validation]

``run`` builds the configuration in Python from the ``cases-dps`` preset: for
each case a DPS cloud and four stochastic clouds of the same particles, all
at ``fraction`` times the paper's particle count (the same for every model,
so the comparison is like for like; 1 is the paper's size), LFA with the
local n_p for cases I and II and the global one for III and IV (as the
paper), Sommerfeld's R_pp (Eq. 17), St_t from the run's T_E, R_fp on-line,
stochastic collisions after 100 fluid steps (as the paper). ``--r-fp-from``
gives the stochastic clouds the constant ``R_fp`` that the DPS cloud of the
same case measured in another run (averaged after ``averages_start_time``),
as the paper did, instead of the on-line estimate; the flow and the initial
particles are the same for the same seeds (one-way coupling), so the two runs
compare directly.

``analyse`` writes ``stochastic_cases.csv`` (time averages after
``averages_start_time``; running collision statistics at their final value)
and ``stochastic_cases_*.png``: q_p^2 over time per model (Fig. 9), the
normalised collision frequency (Fig. 13) and the PDFs of |w| and of the
collision angle (Figs. 11, 12) per case.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import xarray as xr

from stocoll.reproduction import CASES, MODELS

STYLE = {"dps": ("k", "-"), "sop-lfa": ("tab:blue", "--"), "sop-gfa": ("tab:blue", ":"),
         "csop-lfa": ("tab:red", "--"), "csop-gfa": ("tab:red", ":")}


def dps_r_fp(run_dir: Path) -> dict[str, float]:
    """Average R_fp after ``averages_start_time`` of each DPS cloud of a run, by case."""
    from stocoll.config import load_config

    cfg = load_config(run_dir / "config.toml")
    out = {}
    for cc in cfg.particles:
        if cc.collisions == "dps":
            ds = xr.load_dataset(run_dir / f"particles_{cc.name}.nc")
            s = ds.where(ds.time >= cfg.output.averages_start_time, drop=True)
            out[cc.name.split("-")[0]] = float(np.nanmean(s["r_fp"].values))
    return out


def build_config(fraction: float, stop_time: float, cases, models=MODELS, r_fp=None) -> dict:
    """:func:`stocoll.reproduction.build_config` at the 'reduced' scale with another fraction and length."""
    from stocoll.reproduction import Scale, build_config as build

    return build(Scale(fraction, stop_time, None), cases, models, r_fp, name="cases-stochastic")


def run(args) -> None:
    from stocoll.config import load_config
    from stocoll.simulation import Simulation

    r_fp = dps_r_fp(args.r_fp_from) if args.r_fp_from else None
    cfg = load_config(build_config(args.fraction, args.stop_time, args.cases, models=args.models, r_fp=r_fp))
    sim = Simulation(cfg, run_dir=args.output)
    import logging

    logging.basicConfig(level=logging.INFO, format="%(message)s")
    sim.run(progress=False)
    print(f"output: {sim.run_dir}")


def analyse(args) -> None:
    from stocoll.config import load_config

    cfg = load_config(args.run_dir / "config.toml")
    start = cfg.output.averages_start_time
    data, rows = {}, []
    for cc in cfg.particles:
        if cc.collisions == "none":
            continue
        case, model = cc.name.split("-", 1)
        if model not in MODELS:
            continue
        ds = xr.load_dataset(args.run_dir / f"particles_{cc.name}.nc")
        data[(case, model)] = ds
        s = ds.where(ds.time >= start, drop=True)
        mean = lambda k: float(np.nanmean(s[k].values)) if k in s else np.nan  # noqa: E731
        last = lambda k: float(ds[k].values[-1])  # noqa: E731
        rows.append({
            "case": case, "model": model, "particles": ds.attrs["particles"],
            "q_p^2": mean("q_p2"), "q_f@p^2": mean("q_fatp2"), "q_fp": mean("q_fp"), "R_fp": mean("r_fp"),
            "q_fp/(2 q_f@p^2)": mean("qfp_ratio"), "Eq. 49": mean("qfp_ratio_theory"),
            "St_t": mean("st_t"), "f_c [1/s]": mean("collision_frequency"),
            "Eq. 45 [1/s]": mean("collision_frequency_eq45"),
            "f_c normalised": mean("collision_frequency_normalised"), "Eq. 55": mean("collision_frequency_eq55"),
            "R_pp coll": last("r_pp"), "R_fp^coll": last("r_fp_coll"), "mean |w| [m/s]": last("mean_relative_velocity"),
            "mean angle [rad]": last("mean_collision_angle"), "model R_pp": mean("model_r_pp"),
            "collisions": int(last("collisions_total")),
        })
    from dps_cases import write_csv  # noqa: E402  (same directory)

    write_csv(rows, args.out / "stochastic_cases.csv")
    plots(data, args.out, cfg)


def plots(data: dict, out: Path, cfg) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = sorted({c for c, _ in data}, key=lambda c: list(CASES.values()).index(c))
    start = cfg.numerics.time_step * 100
    figs = {"qp2": ("q_p2", r"$q_p^2$ [m$^2$/s$^2$]", "particle kinetic energy (Fig. 9)"),
            "fc": ("collision_frequency_normalised", r"$f_c / (4\sqrt{\pi} d_p^2 n_p \sigma_{f@p})$",
                   "normalised collision frequency (Fig. 13)")}
    for key, (var, ylabel, title) in figs.items():
        fig, axes = plt.subplots(1, len(cases), figsize=(4.2 * len(cases), 3.6), constrained_layout=True,
                                 squeeze=False)
        for ax, case in zip(axes[0], cases):
            for model in MODELS:
                ds = data.get((case, model))
                if ds is None:
                    continue
                col, ls = STYLE[model]
                ax.plot(ds.time, ds[var], color=col, ls=ls, label=model.upper())
            if key == "fc":
                ds = data[(case, "dps")]
                ax.plot(ds.time, ds["collision_frequency_eq55"], color="0.5", lw=1, label="Eq. 55")
            ax.axvline(start, color="0.7", lw=0.8)
            ax.set(xlabel="t [s]", ylabel=ylabel, title=f"{case}: {title}")
        axes[0][0].legend(fontsize=8)
        fig.savefig(out / f"stochastic_cases_{key}.png", dpi=110)
        plt.close(fig)
    fig, axes = plt.subplots(2, len(cases), figsize=(4.2 * len(cases), 7), constrained_layout=True, squeeze=False)
    for j, case in enumerate(cases):
        for model in MODELS:
            ds = data.get((case, model))
            if ds is None:
                continue
            col, ls = STYLE[model]
            axes[0][j].plot(ds["w_bin"], ds["pdf_relative_velocity"], color=col, ls=ls, label=model.upper())
            axes[1][j].plot(ds["angle_bin"], ds["pdf_collision_angle"], color=col, ls=ls, label=model.upper())
        axes[0][j].set(xlabel=r"$|w|$ [m/s]", ylabel="PDF", title=f"{case}: relative velocity (Fig. 11)", xlim=(0, 1.2))
        axes[1][j].set(xlabel="angle between $v_1$ and $v_2$ [rad]", ylabel="PDF",
                       title=f"{case}: collision angle (Fig. 12)")
    axes[0][0].legend(fontsize=8)
    fig.savefig(out / "stochastic_cases_pdfs.png", dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run")
    r.add_argument("--fraction", type=float, default=0.25, help="fraction of the paper's particle counts")
    r.add_argument("--stop-time", type=float, default=0.5)
    r.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    r.add_argument("--output", type=Path, default=None)
    r.add_argument("--models", nargs="+", default=list(MODELS), choices=list(MODELS))
    r.add_argument("--r-fp-from", type=Path, default=None, help="run directory whose DPS R_fp the stochastic "
                   "clouds take as a constant")
    a = sub.add_parser("analyse")
    a.add_argument("run_dir", type=Path)
    a.add_argument("--out", type=Path, default=Path("docs/validation"))
    args = ap.parse_args(argv)
    run(args) if args.command == "run" else analyse(args)


if __name__ == "__main__":
    main()
