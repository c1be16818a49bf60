"""How correlated colliding particles are beyond the fluid they share: from a report's table or a checkpoint.

    python scripts/contact_residual_correlation.py table docs/validation/reproduce-full/table.json
    python scripts/contact_residual_correlation.py checkpoint RUN_DIR [--clouds caseIII-dps ...]

Write a particle's velocity as ``v = B u_f + r``: ``B u_f`` is the part the fluid seen predicts
(``B = <v.u_f> / <u_f.u_f>``) and ``r`` the residual. Two particles in contact see one fluid velocity, so
how alike they are beyond it is the correlation of their residuals.

``table``: two estimates per cloud of the report's ``table.json``, each of the residual correlation ``rho``
of the partners *before* the collision selects them. Both assume isotropic Gaussian residuals
(``stocoll.collisions.fluid_state.colliding_correlation``).

- From the colliding pairs' ``R_pp`` and ``R_fp^coll``: their residual correlation is
  ``c = (R_pp^coll - R_fp^coll^2) / (1 - R_fp^coll^2)``. The selection in proportion to ``|w|`` makes it
  ``c = (7 rho - 1) / (7 - rho)``, so ``rho = (1 + 7 c) / (7 + c)``.
- From the mean ``|w|`` of the colliding pairs: it is ``1.5 sqrt(pi) sqrt(1 - rho) sigma_r``, with
  ``sigma_r^2 = (2/3) q_p^2 (1 - R_fp^2)`` the cloud's residual variance per component.

``checkpoint``: the residual correlation ``<r_i . r_j> / <r . r>`` of the pairs of each cloud's particles,
binned by their distance in diameters. The pairs are found with a periodic k-d tree. Two further estimates:
the pairs listed next to each other in one grid cell (``stochastic.residual_correlation = 'cells'``), and
the cloud's particles taken as they stand at the checkpoint's step.
"""

from __future__ import annotations

import argparse
import json
import math
from itertools import pairwise
from pathlib import Path

import numpy as np

from stocoll.collisions.fluid_state import (
    cell_pair_sums,
    colliding_mean_speed,
    prior_correlation,
)

#: separations [diameters] of the checkpoint's bins
EDGES = (0.0, 1.0, 1.05, 2.0, 4.0, 8.0)


def table(path: Path, models: list[str] | None) -> None:
    rows = json.loads(path.read_text())
    print(f"{path}: residual correlation of the colliding pairs c, and of the partners before selection "
          "(rho from R_pp^coll, rho from mean |w|)")
    print("| case | model | `R_pp` coll | `R_fp^coll` | c | rho (`R_pp`) | rho (`\\|w\\|`) |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        if models and r["model"] not in models:
            continue
        rpp, rfc = r["R_pp coll"], r["R_fp^coll"]
        c = (rpp - rfc**2) / (1.0 - rfc**2)
        sigma_r = math.sqrt(2.0 * r["q_p^2 [m^2/s^2]"] / 3.0 * (1.0 - r["R_fp"] ** 2))
        rho_w = 1.0 - (r["mean |w| [m/s]"] / colliding_mean_speed(sigma_r, 0.0)) ** 2
        print(f"| {r['case']} | {r['model']} | {rpp:.3f} | {rfc:.3f} | {c:+.3f} | {prior_correlation(c):+.3f} "
              f"| {rho_w:+.3f} |")


def checkpoint(run_dir: Path, clouds: list[str] | None) -> None:
    from scipy.spatial import cKDTree

    from stocoll.collisions.cells import cell_lists
    from stocoll.config import load_config

    cfg = load_config(run_dir / "config.toml")
    length, n = cfg.box.length, cfg.numerics.grid_points
    z = np.load(run_dir / "checkpoint.npz", allow_pickle=False)
    names = clouds or [c.name for c in cfg.particles if not c.tracer]
    diameters = {c.name: c.diameter for c in cfg.particles}
    print(f"{run_dir}: particles at step {int(z['fluid/step'])}; residual correlation <r_i.r_j>/<r.r> of pairs "
          "by separation [d_p], and of the neighbours of one grid cell")
    bins = [f"[{a:g}, {b:g})" for a, b in pairwise(EDGES)]
    print("| cloud | B | " + " | ".join(bins) + " | grid cell |")
    print("|---|---|" + "---|" * (len(bins) + 1))
    frame = np.array([n, 0, 0, 0], dtype=np.int64)
    for name in names:
        x, v, uf, ids = (z[f"particles/{name}/{k}"] for k in ("x", "v", "uf", "ids"))
        x = np.mod(x, length)
        b = float(np.sum(v * uf) / np.sum(uf * uf))
        r = v - b * uf
        own = float(np.mean(np.sum(r * r, axis=0)))
        d = diameters[name]
        pairs = cKDTree(x.T, boxsize=length).query_pairs(EDGES[-1] * d, output_type="ndarray")
        sep = x[:, pairs[:, 0]] - x[:, pairs[:, 1]]
        sep -= length * np.round(sep / length)
        dist = np.sqrt(np.sum(sep * sep, axis=0)) / d
        cross = np.sum(r[:, pairs[:, 0]] * r[:, pairs[:, 1]], axis=0)
        cells = []
        for lo, hi in pairwise(EDGES):
            m = (dist >= lo) & (dist < hi)
            cells.append(f"{cross[m].mean() / own:+.3f} ({m.sum()})" if m.any() else "-")
        starts = np.zeros(n**3 + 1, dtype=np.int64)
        order = np.empty(x.shape[1], dtype=np.int64)
        cell_lists(x, ids.astype(np.int64), n / length, frame, np.array([n] * 3, dtype=np.int64), starts, order)
        sums = cell_pair_sums(r, starts, order)
        print(f"| {name} | {b:.3f} | " + " | ".join(cells) + f" | {sums[0] / sums[1]:+.3f} ({int(sums[2])}) |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="mode", required=True)
    t = sub.add_parser("table", help="from a report's table.json")
    t.add_argument("path", type=Path)
    t.add_argument("--models", nargs="*", help="models to show (default: all)")
    c = sub.add_parser("checkpoint", help="from a run's checkpoint.npz")
    c.add_argument("run_dir", type=Path)
    c.add_argument("--clouds", nargs="*", help="clouds (default: every cloud but tracers)")
    args = ap.parse_args()
    if args.mode == "table":
        table(args.path, args.models)
    else:
        checkpoint(args.run_dir, args.clouds)


if __name__ == "__main__":
    main()
