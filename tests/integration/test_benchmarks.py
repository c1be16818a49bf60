"""Every benchmark script runs, at a tiny size, and prints the machine's limits beside its figures.

The figures themselves are not asserted (timings belong to the benchmarks, not to tests); what is
checked is that a script still runs against the kernels' current signatures.
"""

import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"

RUNS = {
    "particles": ["--count", "3000"],
    "collisions": ["--counts", "3000", "--steps", "1"],
    "dps_phases": ["--count", "3000", "--repeats", "1"],
    "interpolation_order": ["--count", "3000", "--repeats", "1"],
    "cost_sweep": ["--counts", "3000", "--steps", "1", "--out", "{tmp}/cost_sweep.json"],
    "cost_flatness": ["--grids", "8", "12", "--steps", "1", "--rounds", "2", "--out", "{tmp}/cost_flatness.json"],
    "coupling": ["--count", "3000", "--steps", "1", "--rounds", "1"],
    "polydisperse": ["--count", "3000", "--steps", "1", "--rounds", "1"],
    "fluid": ["--sizes", "16", "--repeats", "2", "--no-fluidsim"],
    "pair_lists": ["--count", "3000", "--substeps", "8"],
    "lfa_phases": ["--count", "3000", "--steps", "1"],
}


@pytest.mark.parametrize("script", sorted(RUNS))
def test_a_benchmark_runs_at_a_tiny_size(script, tmp_path):
    args = [a.format(tmp=tmp_path) for a in RUNS[script]]
    r = subprocess.run([sys.executable, f"{script}.py", *args], cwd=BENCHMARKS, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-4000:]
    assert "limits measured in this run" in r.stdout or "FFT" in r.stdout, r.stdout[-2000:]
