"""The examples under docs/examples run, at CI size, and their numbers hold."""

import importlib.util
import math
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples"


def load(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_collisions_from_numpy_arrays():
    out = load("collisions_from_numpy").main(["--particles", "20000", "--steps", "60"])
    n = out["counts"]["csop-gfa"]
    f, f_model = out["rates"]["csop-gfa"], out["gfa_frequency"]
    # the GFA accepts with P = 1 - exp(-f dt) per sub-step: rate f (1 - f dt / 2); Poisson error, 4 sigma
    assert n > 200
    assert abs(f / (f_model * (1 - f_model * out["dt"] / 2)) - 1) < 4 / math.sqrt(n)
    # DPS of the same particles collides at the same order of magnitude (kinetic theory: Eq. 45)
    assert 0.5 < out["rates"]["dps"] / out["eq45"] < 2.0
