"""The distributed fluid, particles, stochastic and DPS collisions against serial runs of the same inputs, 2-4 ranks.

Each case runs a script of this folder under ``mpiexec -n P`` (4 ranks
oversubscribe a 2-core machine) and once without a launcher (the serial
backend), and compares rank 0's gathered results. These tests need the MPI
extra (``pip install -e ".[mpi]"``); without it they are skipped, unless
``STOCOLL_REQUIRE_MPI=1`` (set by CI), which makes a missing extra a failure.
"""

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).parent
HAVE_MPI = (importlib.util.find_spec("mpi4py") is not None and importlib.util.find_spec("mpi4py_fft") is not None
            and shutil.which("mpiexec") is not None)
if not HAVE_MPI and os.environ.get("STOCOLL_REQUIRE_MPI") == "1":
    raise RuntimeError("STOCOLL_REQUIRE_MPI=1 but the MPI extra is missing: pip install -e '.[mpi]'")
needs_mpi = pytest.mark.skipif(not HAVE_MPI, reason="MPI extra not installed (pip install -e '.[mpi]')")

ENV = {**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}


def run(script: str, out: Path, *args, ranks: int = 1) -> dict:
    cmd = [sys.executable, str(HERE / script), str(out), *map(str, args)]
    if ranks > 1:
        cmd = ["mpiexec", "-n", str(ranks)] + cmd
    proc = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return dict(np.load(out))


@pytest.fixture(scope="module")
def serial_fluid(tmp_path_factory):
    return run("fluid_run.py", tmp_path_factory.mktemp("serial") / "fluid.npz", 50, "slab")


@needs_mpi
@pytest.mark.parametrize("ranks,layout", [(2, "slab"), (3, "slab"), (4, "pencil")])
def test_distributed_fluid_matches_serial_over_50_steps(serial_fluid, tmp_path, ranks, layout):
    """Forced Smagorinsky LES, 32^3, 50 RK3 steps: the same state to round-off (3 ranks: uneven slabs)."""
    got = run("fluid_run.py", tmp_path / "fluid.npz", 50, layout, ranks=ranks)
    assert got["ranks"] == ranks
    assert tuple(got["layout"]) == ((ranks,) if layout == "slab" else (2, 2))
    ref = serial_fluid
    # round-off: the transforms differ (pyFFTW serial, mpi4py-fft's FFTW distributed) and sums are per rank;
    # a chaotic flow amplifies 1e-16 by at most ~10 per eddy time, and 50 steps are half of one here
    assert np.abs(got["c"] - ref["c"]).max() <= 1e-12 * np.abs(ref["c"]).max()
    assert np.abs(got["u"] - ref["u"]).max() <= 1e-12 * np.abs(ref["u"]).max()
    np.testing.assert_allclose(got["energy"], ref["energy"], rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(got["spectrum"], ref["spectrum"], rtol=1e-11, atol=1e-16)
    if layout == "slab" and 32 % ranks == 0:
        # the volume the scaling model assumes: 39 all-to-alls of the (P-1)/P of a rank's coefficients, plus
        # the step's few reductions (8 bytes each)
        sys.path.insert(0, str(HERE.parents[1] / "benchmarks"))
        from scaling_model import TRANSFORMS, transform_bytes

        assert 0 <= got["sent"] - TRANSFORMS * transform_bytes(32, ranks) <= 256


@pytest.fixture(scope="module")
def serial_particles(tmp_path_factory):
    return run("particles_run.py", tmp_path_factory.mktemp("serial") / "particles.npz", 30)


@needs_mpi
@pytest.mark.parametrize("ranks,layout", [(2, "slab"), (3, "slab"), (4, "pencil")])
def test_particles_in_a_frozen_field_are_bitwise_the_serial_ones(serial_particles, tmp_path, ranks, layout):
    """Tracers (trilinear), inertial (tricubic, Schiller–Naumann) and heavy particles, 30 steps with migration:
    every particle once, with the serial trajectory to the last bit (each particle's arithmetic is the same)."""
    got = run("particles_run.py", tmp_path / "particles.npz", 30, layout, ranks=ranks)
    assert got["migrated"] > 1000  # particles crossed rank boundaries (about 0.5 cell per step)
    for cloud in ("tracers", "inertial", "heavy"):
        ids = got[f"{cloud}_ids"]
        np.testing.assert_array_equal(ids, np.arange(3000))  # none lost, none duplicated
        assert got[f"{cloud}_counts"].size == ranks and got[f"{cloud}_counts"].min() > 0
        for k in ("x", "v", "uf"):
            np.testing.assert_array_equal(got[f"{cloud}_{k}"], serial_particles[f"{cloud}_{k}"])


@pytest.fixture(scope="module")
def serial_stochastic(tmp_path_factory):
    return run("stochastic_run.py", tmp_path_factory.mktemp("serial") / "stochastic.npz", 30)


@needs_mpi
@pytest.mark.parametrize("ranks,layout", [(2, "slab"), (3, "slab"), (4, "pencil")])
def test_stochastic_collisions_on_ranks_are_the_serial_ones(serial_stochastic, tmp_path, ranks, layout):
    """CSOP-GFA, CSOP-LFA (local n_p), SOP-LFA (global n_p), CSOP-GFA with per-cell estimates, 30 steps with
    migration: the same collisions (counted over the ranks) and the serial states to round-off.

    Every draw is keyed by the particle's id, so a rank decides what the serial run decides; only the
    reductions (the estimates' moments, the LFA's cell counts are exact integers) add in another order, a
    relative 1e-16 in ``R_fp`` and ``sigma_p``, which the partner velocities carry into ``v`` (|v| ~ 1 m/s).
    """
    got = run("stochastic_run.py", tmp_path / "stochastic.npz", 30, layout, ranks=ranks)
    ref = serial_stochastic
    assert got["migrated"] > 1000
    for cloud in ("csop-gfa", "csop-lfa-local", "sop-lfa-global", "csop-gfa-cells"):
        np.testing.assert_array_equal(got[f"{cloud}_ids"], np.arange(4000))
        assert got[f"{cloud}_collisions"] == ref[f"{cloud}_collisions"] > 1000
        assert np.abs(got[f"{cloud}_x"] - ref[f"{cloud}_x"]).max() < 1e-12   # [m], box 0.128 m
        assert np.abs(got[f"{cloud}_v"] - ref[f"{cloud}_v"]).max() < 1e-11   # [m/s]
        np.testing.assert_allclose(got[f"{cloud}_inputs"], ref[f"{cloud}_inputs"], rtol=1e-12, atol=1e-14)


@pytest.fixture(scope="module")
def serial_dps(tmp_path_factory):
    return run("dps_run.py", tmp_path_factory.mktemp("serial") / "dps.npz", 10)


@needs_mpi
@pytest.mark.parametrize("ranks,layout,layers", [(2, "slab", 2.0), (3, "slab", 2.0), (4, "pencil", 2.0),
                                                 (2, "slab", 1.0)])
def test_dps_on_ranks_makes_the_serial_collisions(serial_dps, tmp_path, ranks, layout, layers):
    """80 000 spheres of 1 mm at volume fraction 0.04, 10 steps x 4 sub-steps (about 45 000 collisions, chains
    among them, many across rank boundaries): the same collisions and candidate contacts, counted once, and
    the serial states to the last bit. With a first halo of one layer, chains reach beyond it and the
    sub-steps are redone wider: still the serial result."""
    got = run("dps_run.py", tmp_path / "dps.npz", 10, layout, layers, ranks=ranks)
    ref = serial_dps
    assert got["migrated"] > 1000 and ref["collisions"] > 20_000
    assert got["collisions"] == ref["collisions"] and got["candidates"] == ref["candidates"]
    assert (got["retries"] > 0) == (layers < 2.0)
    np.testing.assert_array_equal(got["ids"], np.arange(80_000))
    for k in ("x", "v", "uf"):
        np.testing.assert_array_equal(got[k], ref[k])


@needs_mpi
def test_mpi_example_matches_one_process(tmp_path):
    """examples/mpi_fluid_particles.py: the paper's flow with case-I particles and tracers, 1 process and 2 ranks."""
    script = HERE.parents[1] / "examples" / "mpi_fluid_particles.py"
    args = ["--grid", "32", "--count", "4000", "--steps", "20", "--every", "5"]
    out = {}
    for ranks in (1, 2):
        cmd = [sys.executable, str(script), *args, "--out", str(tmp_path / f"h{ranks}.npz")]
        cmd = (["mpiexec", "-n", str(ranks)] if ranks > 1 else []) + cmd
        proc = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=600, check=False)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
        out[ranks] = dict(np.load(tmp_path / f"h{ranks}.npz"))
    one, two = out[1], out[2]
    assert one["history"].shape == (4, 5) and two["ranks"] == 2 and two["migrated"] > 100
    # q_f^2, dissipation and each cloud's q_p^2: round-off apart (the transforms and sums differ per rank)
    np.testing.assert_allclose(two["history"], one["history"], rtol=1e-11)
