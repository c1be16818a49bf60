"""Getting started: the paper's case I in the Python API — build, run, read the output, plot.

    python examples/getting_started.py [--count 100000] [--stop-time 0.3] [--output runs/getting-started]

The paper's forced flow (64^3 LES, ``hit`` preset) carries case-I particles
(d_p = 656 um, rho_p = 25 kg/m^3) with deterministic hard-sphere collisions
and tracers for the fluid's Lagrangian time. The run writes its statistics
as netCDF; xarray reads them back, matplotlib draws the particles' kinetic
energy and the fluid-particle correlation.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=100_000, help="case-I particles (the paper: 624 270)")
    ap.add_argument("--stop-time", type=float, default=0.3, help="simulated seconds")
    ap.add_argument("--grid", type=int, default=64, help="grid points per side (the paper: 64)")
    ap.add_argument("--output", type=Path, default=Path("runs/getting-started"))
    args = ap.parse_args(argv)

    # 1. build: a preset, changed with the same dotted keys as on the command line
    from stocoll.config import config_to_dict, load_config, validate
    from stocoll.simulation import Simulation

    base = load_config("case1", [f"run.stop_time={args.stop_time}", f"numerics.grid_points={args.grid}",
                                 'particles.0.collisions="dps"', "output.averages_start_time=0.15",
                                 "output.pdf_start_time=0.15"])
    d = config_to_dict(base)  # the same structure as the TOML file
    d["particles"][0].pop("volume_fraction")  # a count instead of the paper's volume fraction
    d["particles"][0]["count"] = args.count
    config = validate(d)
    sim = Simulation(config, run_dir=args.output, overwrite=True)
    print(sim)                                  # every component, in words

    # 2. run: returns the summary (also in summary.json)
    summary = sim.run(progress=False)

    # 3. read: statistics.nc (the flow) and particles_<cloud>.nc (each cloud), with units
    import xarray as xr

    flow = xr.open_dataset(args.output / "statistics.nc", engine="h5netcdf")
    cloud = xr.open_dataset(args.output / "particles_caseI.nc", engine="h5netcdf")
    print(f"q_f^2 = {float(flow.q_f2[-1]):.4f} {flow.q_f2.attrs['units']}, "
          f"R_fp = {float(cloud.r_fp[-1]):.3f}, collisions = {int(cloud.collisions_total[-1])}")

    # 4. plot
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.5), constrained_layout=True)
    a.plot(cloud.time, cloud.q_p2, label="$q_p^2$")
    a.plot(cloud.time, cloud.qp2_theory, ":", label="$q_{fp}/2$ (Eq. 50)")
    a.set(xlabel="t [s]", ylabel="[m$^2$/s$^2$]", title="particle kinetic energy")
    a.legend()
    b.plot(cloud.time, cloud.r_fp)
    b.set(xlabel="t [s]", ylabel="$R_{fp}$", title="fluid-particle correlation (Eq. 21)")
    png = args.output / "getting_started.png"
    fig.savefig(png, dpi=100)
    flow.close()
    cloud.close()
    print(f"figure: {png}")
    return summary


if __name__ == "__main__":
    main()
