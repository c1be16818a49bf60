"""The effect of storing the interpolated field in float32 on the Table 3 statistics, against their error.

    python scripts/field_storage_effect.py config RUN_CONFIG single.toml [--clouds caseIII-dps,caseIV-dps]
    stocoll run single.toml --output runs/float32
    python scripts/field_storage_effect.py compare runs/float32 RUN_DIR [--blocks 4]

``config`` writes the configuration of a finished run (its ``config.toml``) with only the named clouds and
the tracers, and ``numerics.field_storage = 'float32'``: the same flow (one-way clouds do not change it), the
same particles (a cloud's seed and name fix them), read from a field rounded to float32 once per step.

``compare`` prints, for every cloud of the float32 run, each statistic of the report's Table 3 columns in the
two runs, their difference and the float64 run's standard error of the mean, and the ratio of the two:

- time series (``q_p^2``, ``q_fp / (2 q_f@p^2)``, ``R_fp``, ``f_c``): the mean of the samples at
  ``t >= output.averages_start_time``; the error from ``--blocks`` block means of those samples;
- running means over colliding pairs (``R_fp^coll``, ``R_pp``, mean ``|w|``, mean angle): the value at the
  end; the error from the same blocks, each block's mean recovered from the running mean and the running
  count of collisions at its ends (the running means start at ``output.pdf_start_time``).

The collisions counted in the averages are printed too: ``1/sqrt(N)`` is the counting error of ``f_c``, a
second measure of its error. Blocks of 0.09 s are a few Lagrangian times of the fluid (0.026 s) but shorter than the response times of
cases III and IV (0.07-0.13 s), so the errors there are rough (a factor of 2 either way); the test is whether
the float32 differences are far below them.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from pathlib import Path

import numpy as np

from stocoll.statistics.errors import block_standard_error

SERIES = (("q_p2", "q_p^2"), ("qfp_ratio", "q_fp/(2 q_f@p^2)"), ("r_fp", "R_fp"), ("collision_frequency", "f_c"))
RUNNING = (("r_fp_coll", "R_fp^coll"), ("r_pp", "R_pp coll"), ("mean_relative_velocity", "mean \\|w\\|"),
           ("mean_collision_angle", "mean angle"))


def write_config(source: Path, out: Path, clouds: list[str]) -> None:
    """``source`` with only ``clouds`` and the tracers, and the field read in float32, into ``out``."""
    import tomllib

    import tomli_w

    cfg = tomllib.loads(source.read_text())
    names = [c["name"] for c in cfg["particles"]]
    missing = [c for c in clouds if c not in names]
    if missing:
        raise SystemExit(f"--clouds: {', '.join(missing)} not in {source} (clouds: {', '.join(names)})")
    cfg["particles"] = [c for c in cfg["particles"] if c["name"] in clouds or c.get("tracer", False)]
    cfg["numerics"]["field_storage"] = "float32"
    cfg["description"] = (f"{cfg.get('description', '')}; clouds {', '.join(clouds)} only, the field read in "
                          "float32").lstrip("; ")
    out.write_text(tomli_w.dumps(cfg))



def running_block_error(time, value, count, start: float, blocks: int) -> float:
    """Standard error of a running mean over collisions (``value``, with ``count`` collisions since the run's
    start, at the sample ``time``s) from ``blocks`` block means, each recovered from the running sums at its
    ends; the running mean starts at ``start``."""
    before = np.flatnonzero(time < start)
    first = before[-1] if before.size else 0
    c0 = count[first]
    idx = np.linspace(first, time.size - 1, blocks + 1).round().astype(int)
    sums = np.where(count > c0, value * (count - c0), 0.0)
    means = [(sums[b] - sums[a]) / (count[b] - count[a]) for a, b in itertools.pairwise(idx)
             if count[b] > count[a]]
    if len(means) < 2:
        return math.nan
    return float(np.std(means, ddof=1) / math.sqrt(len(means)))


def statistics(run: Path, cloud: str, blocks: int) -> dict[str, tuple[float, float]]:
    """``{variable: (value, standard error)}`` of one cloud of a run (see the module docstring)."""
    import xarray as xr

    from stocoll.config import load_config

    cfg = load_config(run / "config.toml")
    ds = xr.load_dataset(run / f"particles_{cloud}.nc", engine="h5netcdf")
    t = np.asarray(ds["time"], float)
    late = t >= cfg.output.averages_start_time
    out = {}
    for key, _ in SERIES:
        x = np.asarray(ds[key], float)[late]
        out[key] = (float(x.mean()), block_standard_error(x, blocks))
    count = np.asarray(ds["collisions_total"], float)
    for key, _ in RUNNING:
        x = np.asarray(ds[key], float)
        out[key] = (float(x[-1]), running_block_error(t, np.nan_to_num(x), count, cfg.output.pdf_start_time,
                                                      blocks))
    return out


def compare(single: Path, double: Path, blocks: int) -> int:
    clouds = sorted(p.name[len("particles_"):-3] for p in single.glob("particles_*.nc")
                    if p.name != "particles_tracers.nc")
    if not clouds:
        raise SystemExit(f"{single}: no particles_*.nc files but the tracers'")
    print(f"float32 field ({single}) against float64 ({double}); error: {blocks} block means, float64 run")
    print("| cloud | statistic | float64 | float32 | difference | standard error | difference / error |")
    print("|---|---|---|---|---|---|---|")
    worst = 0.0
    for cloud in clouds:
        a, b = statistics(double, cloud, blocks), statistics(single, cloud, blocks)
        for key, label in SERIES + RUNNING:
            (va, se), (vb, _) = a[key], b[key]
            ratio = abs(vb - va) / se if se > 0 else math.nan
            worst = max(worst, ratio) if math.isfinite(ratio) else worst
            print(f"| {cloud} | {label} | {va:.6g} | {vb:.6g} | {vb - va:+.3g} ({(vb - va) / va:+.2e}) | {se:.3g} "
                  f"| {ratio:.3f} |")
    print(f"largest |difference| / error: {worst:.3f}")
    for cloud in clouds:
        n = collisions_averaged(double, cloud)
        if n > 0:
            print(f"{cloud}: {n:.0f} collisions in the float64 run's averages; their counting error "
                  f"1/sqrt(N) = {n ** -0.5:.2e} of f_c")
    return 0


def collisions_averaged(run: Path, cloud: str) -> float:
    """The collisions between the last sample before ``output.averages_start_time`` and the end."""
    import xarray as xr

    from stocoll.config import load_config

    start = load_config(run / "config.toml").output.averages_start_time
    ds = xr.load_dataset(run / f"particles_{cloud}.nc", engine="h5netcdf")
    t, n = np.asarray(ds["time"], float), np.asarray(ds["collisions_total"], float)
    before = np.flatnonzero(t < start)
    return float(n[-1] - n[before[-1] if before.size else 0])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    c = sub.add_parser("config", help="the configuration of the float32 run")
    c.add_argument("source", type=Path, help="config.toml of the float64 run")
    c.add_argument("output", type=Path)
    c.add_argument("--clouds", default="caseIII-dps,caseIV-dps", help="comma-separated cloud names")
    m = sub.add_parser("compare", help="the float32 run's statistics against the float64 run's")
    m.add_argument("single", type=Path, help="the float32 run")
    m.add_argument("double", type=Path, help="the float64 run")
    m.add_argument("--blocks", type=int, default=4)
    args = ap.parse_args(argv)
    if args.command == "config":
        write_config(args.source, args.output, [s.strip() for s in args.clouds.split(",") if s.strip()])
        print(f"wrote {args.output}")
        return 0
    if args.blocks < 2:
        raise SystemExit(f"--blocks = {args.blocks}: at least 2")
    return compare(args.single, args.double, args.blocks)


if __name__ == "__main__":
    sys.exit(main())
