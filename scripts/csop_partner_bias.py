"""What one CSOP collision would do to the particles of a DPS cloud: a Monte Carlo on a checkpoint.

    python scripts/csop_partner_bias.py RUN_DIR [--clouds caseI-dps caseII-dps] [--repeats 4] [--seed 3]

Takes the real particles of each DPS cloud from ``RUN_DIR/checkpoint.npz``
(positions, velocities ``v``, fluid velocity seen ``u_f``: the joint
distribution the flow and the real collisions made), draws for every particle
a CSOP partner (Eq. 30 with the cloud's sigma_p^2, sigma_f^2, R_fp and
Sommerfeld's R_pp at the cloud's St_t from ``summary.json``), an impact point
uniform on the cross-section and the elastic collision, and averages the
change of the real particle's ``|v|^2`` and ``v . u_f`` over the collisions as
each frequency algorithm would select them: every particle alike (uniform),
in proportion to ``|w|`` (LFA, global ``n_p``), or to ``|w| n_p`` with the
local ``n_p`` of the 3x3x3 grid cells around the particle (LFA, local
``n_p``). With real partners (DPS) an elastic pair conserves its summed
energy and, seeing one fluid velocity, its summed ``v . u_f`` (Eq. 48), so
anything not zero here is what the fictitious partner adds per collision.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from stocoll.collisions.correlation import sommerfeld
from stocoll.collisions.partner import elastic_changes, partner_coefficients


def local_number(x: np.ndarray, length: float, n: int) -> np.ndarray:
    """Particles in the 3x3x3 grid cells around each particle, itself excluded."""
    idx = np.floor(x / length * n).astype(np.int64) % n
    cnt = np.zeros((n, n, n))
    np.add.at(cnt, (idx[0], idx[1], idx[2]), 1.0)
    block = sum(np.roll(cnt, (i, j, k), (0, 1, 2)) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1))
    return block[idx[0], idx[1], idx[2]] - 1.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--clouds", nargs="*", help="DPS clouds (default: every DPS cloud of the run)")
    ap.add_argument("--repeats", type=int, default=4)
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args()
    from stocoll.config import load_config

    cfg = load_config(args.run_dir / "config.toml")
    summary = json.loads((args.run_dir / "summary.json").read_text())["particles"]
    z = np.load(args.run_dir / "checkpoint.npz", allow_pickle=False)
    names = args.clouds or [cc.name for cc in cfg.particles if cc.collisions == "dps"]
    rng = np.random.default_rng(args.seed)
    print(f"{args.run_dir}: particles at t = {float(z['fluid/time']):.4g} s")
    print("| cloud | R_fp | R_pp (Eq. 17) | selection | <d\\|v1\\|^2> / (3 sigma_p^2) | "
          "<d(v1.u_f)> / (3 sigma_p sigma_f) |")
    print("|---|---|---|---|---|---|")
    for name in names:
        x, v, uf = (z[f"particles/{name}/{k}"] for k in ("x", "v", "uf"))
        s2, f2 = float(np.mean(v**2)), float(np.mean(uf**2))
        r_fp = float(np.mean(v * uf)) / np.sqrt(s2 * f2)
        r_pp = sommerfeld(summary[name]["st_t"])
        a, b, c, _ = partner_coefficients("csop", r_fp, r_pp, s2, f2)
        nloc = local_number(x, cfg.box.length, cfg.numerics.grid_points)
        out: dict[str, list] = {}
        for _ in range(args.repeats):
            v2 = a * v + b * uf + c * rng.standard_normal(v.shape)  # Eq. 30
            de, dc, wa = elastic_changes(v, v2, uf, rng)
            for sel, wt in (("uniform", np.ones_like(wa)), ("\\|w\\| (LFA, global n_p)", wa),
                            ("\\|w\\| n_p (LFA, local n_p)", wa * nloc)):
                out.setdefault(sel, []).append((np.sum(wt * de) / np.sum(wt) / (3 * s2),
                                                np.sum(wt * dc) / np.sum(wt) / (3 * np.sqrt(s2 * f2))))
        for sel, vals in out.items():
            m, e = np.mean(vals, axis=0), np.std(vals, axis=0) / np.sqrt(len(vals))
            print(f"| {name} | {r_fp:.3f} | {r_pp:.3f} | {sel} | {m[0]:+.4f} +- {e[0]:.4f} | "
                  f"{m[1]:+.4f} +- {e[1]:.4f} |")


if __name__ == "__main__":
    main()
