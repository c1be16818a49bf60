"""The examples under examples run, at CI size, and their numbers hold."""

import importlib.util
import math
import runpy
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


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


def run_script(name, argv, monkeypatch):
    """Run a tutorial script (top-level code, as the docs build runs it) with ``argv``; its globals."""
    monkeypatch.setattr(sys, "argv", [name, *argv])
    return runpy.run_path(str(EXAMPLES / f"{name}.py"), run_name="__main__")


def test_getting_started(tmp_path, monkeypatch):
    done = run_script("getting_started", ["--count", "3000", "--stop-time", "0.02", "--grid", "32", "--output",
                                          str(tmp_path / "gs")], monkeypatch)
    summary = done["summary"]
    assert summary["final_step"] == 30 and (tmp_path / "gs" / "getting_started.png").stat().st_size > 5000
    assert summary["particles"]["caseI"]["model"] == "dps"


def test_compare_models_on_one_flow():
    summary = load("compare_models").main(["--count", "2000", "--stop-time", "0.02", "--grid", "32"])
    models = {name: a["model"] for name, a in summary["particles"].items()}
    assert models == {"dps": "dps", "sop-gfa": "sop-gfa", "csop-gfa": "csop-gfa"}
    # the same particles on the same flow: before the stochastic models start (step 100) all three agree
    q = [a["q_p2"] for a in summary["particles"].values()]
    assert q[1] == q[2]


def test_custom_collision_model():
    summary = load("custom_collision_model").main([])
    assert summary["particles"]["colliding"]["model"] == "damped"
