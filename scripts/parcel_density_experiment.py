"""Case I (or II) at the paper's collision rate with a fifth of the particles: which LFA choice biases CSOP?

    python scripts/parcel_density_experiment.py run [--case I] [--fraction 0.2] [--stop-time 0.45] [--output DIR]
    python scripts/parcel_density_experiment.py analyse RUN_DIR --reference FULL_RUN_DIR [--out FILE]

At the paper's number density (``stocoll reproduce --scale full``) CSOP-LFA
with the local ``n_p`` keeps more particle kinetic energy than DPS in cases I
and II. To find which ingredient does it without paying for the full count
five times, each stochastic cloud here holds ``fraction`` of the paper's
particles as parcels of weight ``1 / fraction`` (``stochastic.weight``: the
partners' number density is the paper's, so the collision rate is too), and
the variants differ in one setting each:

- ``csop-lfa``: as the reproduction (local ``n_p`` from the 3x3x3 cells, global estimates);
- ``csop-lfa-global``: the global ``n_p``;
- ``csop-lfa-cells``: local ``n_p`` and per-cell estimates of sigma_p, sigma_f, R_fp (4^3 cells; R_pp
  projected onto Eq. 26 where a cell's R_fp needs it);
- ``csop-gfa``: as the reproduction.

The flow, seeded, is the reproduction's (one-way coupling), so ``analyse``
compares every variant with the DPS cloud (and the full-count CSOP clouds) of
a full reproduction run over the same averaging window: ``q_p^2``, ``R_fp``,
``f_c``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import xarray as xr

VARIANTS = {
    "csop-lfa": {},
    "csop-lfa-global": {"number_density": "global"},
    "csop-lfa-cells": {"estimates": "cells", "covariance": "project"},  # a cell may leave Eq. 26 early on
    "csop-gfa": {},
}


def build_config(case: str, fraction: float, stop_time: float) -> dict:
    from stocoll.reproduction import CASES, Scale, build_config as build

    base = build(Scale(fraction, stop_time, None), (case,), ("csop-lfa", "csop-gfa"), name="parcel-density")
    template = {c["name"].split("-", 1)[1]: c for c in base["particles"] if not c.get("tracer")}
    clouds = [c for c in base["particles"] if c.get("tracer")]
    for name, change in VARIANTS.items():
        model = "csop-gfa" if name == "csop-gfa" else "csop-lfa"
        c = json.loads(json.dumps(template[model]))
        c["name"] = f"{CASES[case]}-{name}"
        c["stochastic"] = {**c["stochastic"], **change, "weight": 1.0 / fraction}
        clouds.append(c)
    base["particles"] = clouds
    base["description"] = (f"case {case} at the paper's collision rate with {fraction:g} of its particles as "
                           f"parcels of weight {1 / fraction:g}: CSOP-LFA variants")
    return base


def window_mean(ds, var: str, t0: float, t1: float) -> float:
    m = (ds.time.values >= t0) & (ds.time.values <= t1 + 1e-12)
    v = ds[var].values[m]
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else float("nan")


def analyse(run_dir: Path, reference: Path, out: Path | None) -> str:
    from stocoll.config import load_config

    cfg = load_config(run_dir / "config.toml")
    t0 = cfg.output.averages_start_time
    t1 = cfg.run.stop_time
    rows = []
    for cc in cfg.particles:
        if cc.tracer:
            continue
        ds = xr.load_dataset(run_dir / f"particles_{cc.name}.nc", engine="h5netcdf")
        rows.append((f"{cc.name} (weight {cc.stochastic.weight:g}, {cc.count} particles)", ds))
    case = cfg.particles[-1].name.split("-")[0]
    for model in ("dps", "csop-lfa", "csop-gfa"):
        f = reference / f"particles_{case}-{model}.nc"
        if f.exists():
            rows.append((f"{case}-{model} of {reference.name} (full count)", xr.load_dataset(f, engine="h5netcdf")))
    ref = next(ds for name, ds in rows if name.endswith("dps of " + reference.name + " (full count)"))
    q_ref = window_mean(ref, "q_p2", t0, t1)
    lines = [f"averages over {t0:g} s <= t <= {t1:g} s; q_p^2 against the full-count DPS cloud", "",
             "| cloud | q_p^2 [m^2/s^2] | vs DPS | R_fp | f_c [1/s] |", "|---|---|---|---|---|"]
    for name, ds in rows:
        q = window_mean(ds, "q_p2", t0, t1)
        lines.append(f"| {name} | {q:.4f} | {100 * (q - q_ref) / q_ref:+.1f} % | {window_mean(ds, 'r_fp', t0, t1):.3f}"
                     f" | {window_mean(ds, 'collision_frequency', t0, t1):.1f} |")
    text = "\n".join(lines) + "\n"
    if out is not None:
        out.write_text(text)
    return text


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--case", default="I", choices=["I", "II", "III", "IV"])
    r.add_argument("--fraction", type=float, default=0.2)
    r.add_argument("--stop-time", type=float, default=0.45)
    r.add_argument("--output", type=Path)
    a = sub.add_parser("analyse")
    a.add_argument("run_dir", type=Path)
    a.add_argument("--reference", type=Path, required=True, help="a full-scale reproduction run directory")
    a.add_argument("--out", type=Path)
    args = ap.parse_args()
    if args.cmd == "run":
        from stocoll.config import load_config
        from stocoll.simulation import Simulation

        if not 0 < args.fraction <= 1:
            ap.error(f"--fraction {args.fraction}: must be in (0, 1]")
        sim = Simulation(load_config(build_config(args.case, args.fraction, args.stop_time)), run_dir=args.output)
        sim.run(progress=False)
        print(sim.run_dir)
    else:
        print(analyse(args.run_dir, args.reference, args.out))


if __name__ == "__main__":
    main()
