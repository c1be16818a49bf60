"""The command line end to end: presets, check, run, resume, plot, bad config."""

import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from stocoll.cli import main
from stocoll.config import load_config
from stocoll.io import load_checkpoint, open_statistics
from stocoll.simulation import Simulation


def invoke(*args):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_presets_lists_shipped_presets():
    r = invoke("presets")
    assert r.exit_code == 0
    for name in ("hit", "smoke", "tgv"):
        assert name in r.output


def test_check_prints_derived_quantities_and_resolved_config():
    r = invoke("check", "hit")
    assert r.exit_code == 0
    assert "kinematic viscosity nu" in r.output and "1.47e-05" in r.output
    assert "CFL linear stability bound" in r.output
    assert "[forcing]" in r.output and "target_energy = 0.135" in r.output


def test_check_bad_config_fails_with_clear_message(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[fluid]\nviscosity = -2.0\n[numerics]\ngrid_point = 32\n[run]\nstop_steps = 3\n")
    r = CliRunner().invoke(main, ["check", str(p)])
    assert r.exit_code != 0
    assert "fluid.viscosity = -2.0" in r.output and "did you mean 'grid_points'" in r.output
    assert "Traceback" not in r.output


def test_run_writes_run_directory(tmp_path):
    out = tmp_path / "run"
    r = invoke("run", "smoke", "--output", str(out), "--no-progress")
    assert r.exit_code == 0, r.output
    for name in ("config.toml", "run.json", "log.txt", "statistics.nc", "checkpoint.npz", "summary.json",
                 "figures/fluid_history.png", "figures/spectrum.png", "figures/particles.png"):
        assert (out / name).is_file(), name
    assert str(out.resolve()) in r.output
    ds = xr.open_dataset(out / "statistics.nc", engine="h5netcdf")
    assert ds["q_f2"].attrs["units"] == "m^2/s^2"
    assert ds.sizes["time"] == 24 // 4 + 1
    assert "config_toml" in ds.attrs and "stocoll" in ds.attrs["source"]
    assert np.all(np.isfinite(ds["q_f2"].values))
    ds.close()
    assert load_config(out / "config.toml") == load_config("smoke")


def test_interrupted_and_resumed_run_is_identical(tmp_path):
    full = tmp_path / "full"
    part = tmp_path / "part"
    Simulation(load_config("smoke"), run_dir=full).run(progress=False)
    # interrupted after 10 steps (not on a checkpoint step) ...
    Simulation(load_config("smoke"), run_dir=part).run(until_step=10, progress=False)
    assert load_checkpoint(part / "checkpoint.npz")["fluid"]["step"] == 10
    # ... and continued from the command line
    r = invoke("run", "--resume", str(part), "--no-progress", "--no-plot")
    assert r.exit_code == 0, r.output
    a, b = open_statistics(full), open_statistics(part)
    for name in list(a.data_vars):
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    for cloud in ("heavy", "tracers", "colliding"):  # the smoke preset's particle clouds
        a, b = xr.load_dataset(full / f"particles_{cloud}.nc"), xr.load_dataset(part / f"particles_{cloud}.nc")
        for name in list(a.data_vars):
            np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=f"{cloud}: {name}")
    ca, cb = load_checkpoint(full / "checkpoint.npz"), load_checkpoint(part / "checkpoint.npz")
    np.testing.assert_array_equal(ca["fluid"]["c"], cb["fluid"]["c"])
    for cloud in ("heavy", "tracers", "colliding"):
        for key in ("x", "v", "uf", "ids"):
            np.testing.assert_array_equal(ca["particles"][cloud][key], cb["particles"][cloud][key])


def test_resume_of_finished_run_does_nothing(tmp_path):
    out = tmp_path / "r"
    Simulation(load_config("smoke", ["run.stop_steps=4"]), run_dir=out).run(progress=False)
    r = invoke("run", "--resume", str(out), "--no-progress", "--no-plot")
    assert r.exit_code == 0 and "nothing to do" in r.output


def test_plot_redraws_figures(tmp_path):
    out = tmp_path / "r"
    Simulation(load_config("smoke", ["run.stop_steps=8"]), run_dir=out).run(progress=False)
    r = invoke("plot", str(out))
    assert r.exit_code == 0 and (out / "figures" / "spectrum.png").is_file()


def test_unstable_time_step_stops_with_clear_message(tmp_path):
    r = CliRunner().invoke(main, ["run", "smoke", "--set", "numerics.time_step=0.02", "--output",
                                  str(tmp_path / "u"), "--no-progress"])
    assert r.exit_code != 0
    assert "CFL" in r.output and "numerics.time_step" in r.output
    assert "Traceback" not in r.output


def test_console_script_runs():
    r = subprocess.run([sys.executable, "-m", "stocoll.cli", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "run" in r.stdout


@pytest.mark.parametrize("planner,modes", [
    ("estimate", ((1, "components"), (2, "components"), (2, "transform"))),
    # measured plans are chosen by timing: a 2-thread plan may be another algorithm (round-off apart),
    # so with "measure" only whole-field parallelism, always on 1-thread plans, is bitwise reproducible
    ("measure", ((1, "components"), (2, "components"))),
])
def test_same_seed_same_result_whatever_the_thread_count(planner, modes):
    """1 or 2 threads (and whole-field or in-transform FFT parallelism): bitwise the same run."""
    runs = []
    for threads, parallelism in modes:
        cfg = load_config("smoke", [f"numerics.threads={threads}", f"numerics.fft_planner=\"{planner}\"",
                                    f"numerics.fft_parallelism=\"{parallelism}\"", "numerics.grid_points=24",
                                    "run.stop_steps=12"])
        sim = Simulation(cfg, write=False)
        sim.run(progress=False)
        runs.append((sim.fluid.c.copy(), sim.series.column("q_f2"), sim.particles.clouds[0].x.copy(),
                     sim.particles.clouds[0].recorder.series.column("q_fp"), sim.particles.clouds[2].v.copy(),
                     sim.particles.clouds[2].recorder.series.column("collisions_total")))
    for run in runs[1:]:
        for a, b in zip(run, runs[0]):
            np.testing.assert_array_equal(a, b)


def test_snapshots_open_in_xarray(tmp_path):
    out = tmp_path / "s"
    r = invoke("run", "smoke", "--set", "output.snapshots=12", "--set", "output.particle_snapshots=12", "--set",
               "run.stop_steps=12", "--output", str(out), "--no-progress", "--no-plot")
    assert r.exit_code == 0, r.output
    p = xr.load_dataset(out / "snapshots" / "particles_heavy_00000012.nc")
    np.testing.assert_array_equal(p["id"].values, np.arange(2000))
    assert p["x"].attrs["units"] == "m" and np.all((p["x"] >= 0) & (p["x"] < 0.128))
    files = sorted((out / "snapshots").glob("velocity_*.nc"))
    assert [f.name for f in files] == ["velocity_00000000.nc", "velocity_00000012.nc"]
    ds = xr.open_dataset(files[-1], engine="h5netcdf")
    # CF order (z, y, x), the order CF readers (VTK's, ParaView's) map to their axes; time a scalar coordinate
    assert ds["u_x"].dims == ("z", "y", "x") and ds["u_x"].attrs["units"] == "m/s"
    assert ds.attrs["step"] == 12 and ds.attrs["Conventions"] == "CF-1.8" and ds["time"].attrs["units"] == "s"
    ds.close()
    assert (out / "snapshots" / "velocity.xdmf").is_file() and (out / "snapshots" / "particles_heavy.xdmf").is_file()


def test_non_finite_state_stops_the_run():
    from stocoll.fluid import SimulationDiverged

    sim = Simulation(load_config("smoke"), write=False)
    sim.fluid.c[0, 1, 1, 1] = np.nan
    with pytest.raises(SimulationDiverged, match="numerics.time_step"):
        sim.run(progress=False)


def test_resume_without_checkpoint_is_a_clear_error(tmp_path):
    (tmp_path / "config.toml").write_text("[run]\nstop_steps = 2\n")
    r = CliRunner().invoke(main, ["run", "--resume", str(tmp_path)])
    assert r.exit_code != 0 and "no checkpoint" in r.output
