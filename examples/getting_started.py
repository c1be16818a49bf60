"""
Getting started: the paper's case I in the Python API
=====================================================

This tutorial builds the paper's forced flow (a 64³ LES of isotropic
turbulence, the ``hit`` preset) carrying its case-I particles (``d_p`` =
656 µm, ``rho_p`` = 25 kg/m³, deterministic hard-sphere collisions) and
tracers, runs it, reads the output with xarray and plots the particles'
kinetic energy and their correlation with the fluid they see.

Run it as a script, at the size you want::

    python examples/getting_started.py [--count 100000] [--stop-time 0.3] [--grid 64] [--output DIR]

(The paper's case I has 624 270 particles and averages over 0.25–0.6 s; the
defaults here take a few minutes on two cores, and this page was built with a
smaller run: its arguments are printed below.)
"""

# %%
# The arguments
# -------------
# Every size is a command-line argument, so the same script serves this page
# (built at a small size) and a real run.
import argparse
import sys
from pathlib import Path

parser = argparse.ArgumentParser(description="The paper's case I in the Python API")
parser.add_argument("--count", type=int, default=100_000, help="case-I particles (the paper: 624 270)")
parser.add_argument("--stop-time", type=float, default=0.3, help="simulated seconds")
parser.add_argument("--grid", type=int, default=64, help="grid points per side (the paper: 64)")
parser.add_argument("--output", type=Path, default=Path("runs/getting-started"), help="run directory")
args = parser.parse_args(sys.argv[1:])
print(vars(args))

# %%
# 1. Build
# --------
# A configuration starts from a shipped preset (``stocoll presets`` lists
# them) changed with the same dotted keys as ``stocoll run --set``. It is
# validated as a whole: a wrong key or a value out of range is an error that
# names the parameter, its value and the allowed range, before any work. The
# dict form is the same structure as a TOML file, which lets us give the
# cloud a particle count instead of the paper's volume fraction.
from stocoll.config import config_to_dict, load_config, validate
from stocoll.simulation import Simulation

start = min(0.15, args.stop_time / 2)  # averages and PDFs after the particles forget their initial velocity
base = load_config("case1", [f"run.stop_time={args.stop_time}", f"numerics.grid_points={args.grid}",
                             'particles.0.collisions="dps"', f"output.averages_start_time={start}",
                             f"output.pdf_start_time={start}"])
d = config_to_dict(base)
d["particles"][0].pop("volume_fraction")
d["particles"][0]["count"] = args.count
config = validate(d)

# ``overwrite=True`` moves an earlier run in that directory aside; nothing is deleted
sim = Simulation(config, run_dir=args.output, overwrite=True)
print(sim)

# %%
# 2. Run
# ------
# ``run`` advances the flow and every cloud to ``run.stop_time``, writes the
# statistics on their schedule, checkpoints, and returns the summary (also
# written as ``summary.json``): averages after the spin-up, throughput.
summary = sim.run(progress=False)
caseI = summary["particles"]["caseI"]
print(f"{summary['final_step']} steps; caseI: q_p^2 = {caseI['q_p2']:.4f} m^2/s^2, R_fp = {caseI['r_fp']:.3f}")

# %%
# 3. Read
# -------
# ``statistics.nc`` holds the flow's statistics over time and
# ``particles_<cloud>.nc`` each cloud's: netCDF with units in the attributes,
# opened by xarray.
import xarray as xr

flow = xr.open_dataset(args.output / "statistics.nc", engine="h5netcdf")
cloud = xr.open_dataset(args.output / "particles_caseI.nc", engine="h5netcdf")
print(f"q_f^2 = {float(flow.q_f2[-1]):.4f} {flow.q_f2.attrs['units']}, "
      f"R_fp = {float(cloud.r_fp[-1]):.3f}, collisions = {int(cloud.collisions_total[-1])}")
print(sorted(cloud.data_vars)[:12], "...")

# %%
# 4. Plot
# -------
# The particles' kinetic energy beside the theory of Eq. 50 (half the
# fluid–particle covariance, which the particles follow once they have
# forgotten their initial velocity), and the fluid–particle correlation
# ``R_fp`` (Eq. 21), the input of CSOP. (At the paper's size, 624 270
# particles averaged over 0.25–0.6 s, the committed full-scale reproduction
# measures ``R_fp`` = 0.811 for this cloud against Table 3's 0.82.)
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

# %%
# Where next
# ----------
# - The same particles with every collision model on one flow:
#   ``examples/compare_models.py``; the paper's four cases and its figures:
#   ``stocoll reproduce --scale reduced``.
# - Every parameter a configuration takes, with its unit, default and range:
#   the configuration reference; every model it can name, with its
#   equations: the models page.
# - A collision model of your own: ``examples/custom_collision_model.py``.
