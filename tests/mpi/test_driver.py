"""``mpiexec -n P stocoll run``: the same files as one process, checkpoints written on N ranks resumed on M.

The case (``driver_case.toml``): a 16^3 forced LES with heavy particles, tracers and a CSOP-LFA cloud (local
``n_p``), 24 steps, every output on (statistics, spectra, particle statistics with the Lagrangian
autocorrelation, collision statistics, checkpoints, velocity and particle snapshots). Needs the MPI extra;
skipped without it unless ``STOCOLL_REQUIRE_MPI=1``.
"""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from test_mpi import ENV, needs_mpi

HERE = Path(__file__).parent
CASE = HERE / "driver_case.toml"
STOCOLL = str(Path(sys.executable).parent / "stocoll")


def launch(args, ranks, cwd):
    cmd = ([] if ranks == 1 else ["mpiexec", "-n", str(ranks)]) + args
    proc = subprocess.run(cmd, env=ENV, cwd=cwd, capture_output=True, text=True, timeout=600, check=False)
    return proc


def stocoll_run(out: Path, ranks: int, *extra, case=CASE):
    proc = launch([STOCOLL, "run", str(case), "--output", str(out), "--no-plot", "--no-progress", *extra], ranks,
                  out.parent)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc


def run_part(out: Path, ranks: int, until: int, case=CASE):
    """Run the case to step ``until`` (a checkpoint there, as if interrupted) on ``ranks``."""
    code = (f"from stocoll.simulation import Simulation; "
            f"Simulation({str(case)!r}, run_dir={str(out)!r}).run(until_step={until}, progress=False)")
    proc = launch([sys.executable, "-c", code], ranks, out.parent)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]


def assert_same_output(a: Path, b: Path):
    """Every variable of every file equal to round-off: relative 1e-10 of its largest value (the fluid differs
    at 1e-15 between the transforms; 24 steps of a chaotic flow grow it by far less than 1e5)."""
    files = sorted(p.name for p in a.glob("*.nc"))
    assert files == sorted(p.name for p in b.glob("*.nc")) and len(files) > 1
    for name in files:
        with xr.open_dataset(a / name, engine="h5netcdf") as x, xr.open_dataset(b / name, engine="h5netcdf") as y:
            assert set(x.data_vars) == set(y.data_vars), name
            assert x.attrs.get("particles") == y.attrs.get("particles"), name
            for v in x.data_vars:
                p, q = np.asarray(x[v], float), np.asarray(y[v], float)
                np.testing.assert_array_equal(np.isfinite(p), np.isfinite(q), err_msg=f"{name}:{v}")
                ok = np.isfinite(p)
                if not ok.any():
                    continue
                # max |div u| is itself round-off (1e-13 1/s): compared in absolute terms
                atol = 1e-11 if v == "max_divergence" else 1e-10 * np.abs(p[ok]).max()
                np.testing.assert_allclose(q[ok], p[ok], rtol=0, atol=atol, err_msg=f"{name}:{v}")


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "run"
    stocoll_run(out, 1)
    return out


@needs_mpi
def test_two_ranks_write_the_files_of_one(serial_run, tmp_path):
    proc = stocoll_run(tmp_path / "run", 2)
    assert_same_output(serial_run, tmp_path / "run")
    assert sorted(os.listdir(tmp_path / "run" / "snapshots")) == sorted(os.listdir(serial_run / "snapshots"))
    with xr.open_dataset(serial_run / "snapshots" / "velocity_00000024.nc", engine="h5netcdf") as x, \
            xr.open_dataset(tmp_path / "run" / "snapshots" / "velocity_00000024.nc", engine="h5netcdf") as y:
        for v in x.data_vars:
            np.testing.assert_allclose(y[v], x[v], rtol=0, atol=1e-12)  # [m/s]: the whole field, gathered
    assert proc.stderr.count("run finished") == 1  # one rank logs
    summary = (tmp_path / "run" / "summary.json").read_text()
    assert '"particles"' in summary and "csop" in summary


@needs_mpi
@pytest.mark.parametrize("first,then", [(2, 3), (3, 1), (1, 2)])
def test_a_checkpoint_of_n_ranks_resumes_on_m(serial_run, tmp_path, first, then):
    """Half the run on ``first`` ranks, the rest resumed from its checkpoint on ``then``: the serial files."""
    out = tmp_path / "run"
    run_part(out, first, 12)
    proc = launch([STOCOLL, "run", "--resume", str(out), "--no-plot", "--no-progress"], then, tmp_path)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert_same_output(serial_run, out)


def largest_difference(a: Path, b: Path, name: str) -> float:
    """The largest difference between two runs' ``name`` files, each variable's relative to its largest value."""
    worst = 0.0
    with xr.open_dataset(a / name, engine="h5netcdf") as x, xr.open_dataset(b / name, engine="h5netcdf") as y:
        for v in x.data_vars:
            p, q = np.asarray(x[v], float), np.asarray(y[v], float)
            ok = np.isfinite(p) & np.isfinite(q)
            scale = np.abs(p[ok]).max() if ok.any() else 0.0
            if scale > 0:
                worst = max(worst, float(np.abs(p[ok] - q[ok]).max() / scale))
    return worst


@needs_mpi
def test_a_float32_field_on_ranks_writes_the_files_of_one(serial_run, tmp_path):
    """``numerics.field_storage = 'float32'``: 2 ranks write the files of one process. Against the float64
    run the fluid is the same to the last bit (one-way clouds) and every particle file differs, by the
    field's rounding (2^-24 = 6e-8 relative) grown over 24 steps: below 1e-5 of each variable's largest
    value (measured: 3e-7)."""
    single = ("--set", "numerics.field_storage=float32")
    stocoll_run(tmp_path / "one", 1, *single)
    stocoll_run(tmp_path / "two", 2, *single)
    assert_same_output(tmp_path / "one", tmp_path / "two")
    assert "particles read the field in float32" in (tmp_path / "one" / "log.txt").read_text()
    assert largest_difference(serial_run, tmp_path / "one", "statistics.nc") == 0.0
    particle_files = sorted(p.name for p in serial_run.glob("particles_*.nc"))
    assert len(particle_files) == 3
    for name in particle_files:
        assert 0.0 < largest_difference(serial_run, tmp_path / "one", name) < 1e-5, name


@needs_mpi
def test_the_smoke_preset_with_dps_on_ranks(tmp_path):
    """The smoke preset: heavy particles, tracers, a DPS cloud and an SOP-GFA cloud; 2 ranks write the files
    of one process (the DPS collisions the same, counted once)."""
    stocoll_run(tmp_path / "one", 1, case="smoke")
    stocoll_run(tmp_path / "two", 2, case="smoke")
    assert_same_output(tmp_path / "one", tmp_path / "two")


@needs_mpi
@pytest.mark.parametrize("case", ["two_way_case.toml", "two_way_csop_case.toml"])
def test_two_way_coupling_with_gravity_on_ranks_writes_the_files_of_one(tmp_path, case):
    """A settling two-way cloud (DPS; CSOP-LFA with the local n_p) and one-way tracers in the flow it
    changes: the spread force summed over the ranks' ghost layers, the mean pressure gradient reduced over
    them; 2 ranks write the files of one."""
    case = HERE / case
    stocoll_run(tmp_path / "one", 1, case=case)
    stocoll_run(tmp_path / "two", 2, case=case)
    assert_same_output(tmp_path / "one", tmp_path / "two")


@needs_mpi
def test_polydisperse_clouds_on_ranks_write_the_files_of_one(tmp_path):
    """Size classes on ranks (``polydisperse_case.toml``): a two-way inelastic DPS cloud (``e_c = 0.9``) of two diameters
    and masses whose ghosts carry their class, CSOP-LFA with each class's local n_p over the ranks' ghost cells, SOP-GFA with
    per-class estimates reduced over the ranks; 2 ranks write the files of one (per-class statistics and the
    collisions per pair of classes included)."""
    case = HERE / "polydisperse_case.toml"
    stocoll_run(tmp_path / "one", 1, case=case)
    stocoll_run(tmp_path / "two", 2, case=case)
    assert_same_output(tmp_path / "one", tmp_path / "two")
    with xr.open_dataset(tmp_path / "one" / "particles_dps.nc", engine="h5netcdf") as ds:
        assert float(ds["collision_frequency_c0_c1"][-4:].sum()) > 0  # the classes collide with each other
    # half the run on 2 ranks, resumed from its checkpoint on 1: each particle's class, the classes'
    # estimates and collision counts come back
    out = tmp_path / "resumed"
    run_part(out, 2, 12, case=case)
    proc = launch([STOCOLL, "run", "--resume", str(out), "--no-plot", "--no-progress"], 1, tmp_path)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert_same_output(tmp_path / "one", out)


@needs_mpi
@pytest.mark.parametrize("ranks", [2, 3])
def test_real_partners_on_ranks_write_the_files_of_one(tmp_path, ranks):
    """The neighbour and pair models (``local_partners_case.toml``): partners listed per cell, in id order,
    over each rank's block and its ghost cells (neighbour) or its own cells (pairs; with subcells, or nearest
    neighbours in turn or the closest first, listed after every push with the particles that crossed into the block since the step
    began, or colliding after every fifth push only), so every particle
    meets the partner it meets on one process; a run on 2 or 3 ranks writes the files of one, and half of it
    resumed from its checkpoint on another count too. So do the CSOP clouds conditioned on the fluid's
    state, whose per-particle u_f of the last step, or fluid velocity at the departure point, migrates and is
    checkpointed with its particles, one of them with its partner's residual correlated as its neighbours' in
    a rank's grid cells."""
    case = HERE / "local_partners_case.toml"
    stocoll_run(tmp_path / "one", 1, case=case)
    stocoll_run(tmp_path / "many", ranks, case=case)
    assert_same_output(tmp_path / "one", tmp_path / "many")
    with xr.open_dataset(tmp_path / "one" / "particles_neighbour.nc", engine="h5netcdf") as ds:
        assert float(ds["collisions_total"][-1]) > 100  # they collide
    for name in ("pairs", "pairs-subcells", "pairs-nearest", "pairs-nearest-dt5", "pairs-closest", "csop-acceleration",
                 "csop-fluid-acceleration", "csop-fluid-acc-corr"):
        with xr.open_dataset(tmp_path / "one" / f"particles_{name}.nc", engine="h5netcdf") as ds:
            assert float(ds["collisions_total"][-1]) > 100
    with xr.open_dataset(tmp_path / "one" / "particles_csop-fluid-acc-corr.nc", engine="h5netcdf") as ds:
        rho = np.asarray(ds["model_residual_correlation"])
        assert np.all(np.abs(rho[np.isfinite(rho)]) < 1) and np.isfinite(rho[-1])  # estimated, used
    out = tmp_path / "resumed"
    run_part(out, ranks, 12, case=case)
    proc = launch([STOCOLL, "run", "--resume", str(out), "--no-plot", "--no-progress"], 1, tmp_path)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert_same_output(tmp_path / "one", out)


@needs_mpi
def test_blocks_thinner_than_the_ghost_layer_are_refused(tmp_path):
    """8^3 on 3 slabs (3, 3, 2 planes) with tricubic particles (ghost layer 2 below, 3 above): one message."""
    proc = launch([STOCOLL, "run", str(CASE), "--set", "numerics.grid_points=8", "--output",
                   str(tmp_path / "run"), "--no-plot"], 3, tmp_path)
    assert proc.returncode == 1
    assert proc.stderr.count("numerics.grid_points = 8 on 3 ranks") == 1, proc.stderr
    assert not (tmp_path / "run").exists()


@needs_mpi
def test_a_time_step_beyond_the_ghost_layer_is_refused_before_work(tmp_path):
    """dt six times the case's: particles may cross about 1.2 cells per step, more than the 1 cell of the
    velocity's ghost layer; refused on 2 ranks before any work (one process runs it: no ghost layer there)."""
    proc = launch([STOCOLL, "run", str(CASE), "--set", "numerics.time_step=4e-3", "--output",
                   str(tmp_path / "run"), "--no-plot"], 2, tmp_path)
    assert proc.returncode == 1
    assert proc.stderr.count("numerics.time_step = 0.004 s: a particle moving with this flow may cross") == 1, \
        proc.stderr
    assert "allowed: time_step below" in proc.stderr
    assert not (tmp_path / "run").exists()


@needs_mpi
def test_the_smoke_reproduction_on_two_ranks_gives_the_committed_table(tmp_path):
    """``mpiexec -n 2 stocoll reproduce --scale smoke``: the four cases with every model, DPS included, on two
    ranks; rank 0 writes the report, whose Table 3 rows are the committed serial ones to round-off."""
    import json

    out = tmp_path / "repro"
    proc = launch([STOCOLL, "reproduce", "--scale", "smoke", "--output", str(out), "--no-progress"], 2, tmp_path)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    rows = json.loads((out / "report" / "table.json").read_text())
    before = json.loads((HERE.parent / "data" / "smoke_table_before.json").read_text())
    assert len(rows) == len(before) == 20
    for r, b in zip(rows, before):
        for key, value in b.items():
            if key == "cost / DPS" or not isinstance(value, float):
                assert key == "cost / DPS" or r[key] == value, (key, r[key], value)
                continue
            assert abs(r[key] - value) <= 1e-9 * max(abs(value), 1e-300), (r["case"], r["model"], key, r[key], value)
    # the report rebuilt from the files under mpiexec: rank 0 writes it, once
    proc = launch([STOCOLL, "report", str(out), "--output", str(tmp_path / "again")], 2, tmp_path)
    assert proc.returncode == 0 and proc.stdout.count("report:") == 1, proc.stdout + proc.stderr
    assert json.loads((tmp_path / "again" / "table.json").read_text()) == rows
