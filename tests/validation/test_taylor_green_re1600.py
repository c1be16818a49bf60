"""3-D Taylor-Green vortex at Re = 1600 (DNS mode) against the 512^3 spectral reference.

CI-affordable version of ``scripts/validate_tgv.py``: 32^3 and 64^3 to t = 10
(the dissipation peak is at t = 8.97). The full 64^3/128^3 comparison to
t = 20 is in docs/fluid.md.
"""

import numpy as np
import pytest

from stocoll.simulation import Simulation
from stocoll.validation import load_tgv_reference, tgv_config


@pytest.fixture(scope="module")
def reference():
    return load_tgv_reference()


@pytest.fixture(scope="module")
def runs():
    out = {}
    for n in (32, 64):
        sim = Simulation(tgv_config(grid_points=n, stop_time=10.0, time_step=0.02, statistics_every=5,
                                    **{"output.autocorrelation": 0}), write=False)
        sim.run(progress=False)
        out[n] = (np.asarray(sim.series.time), sim.series.column("q_f2"), sim.series.column("eps_res"))
    return out


def errors(run, ref, tmax):
    t, e, d = run
    m = t <= tmax + 1e-9
    e_ref = np.interp(t[m], ref["t"], ref["energy"])
    d_ref = np.interp(t[m], ref["t"], ref["dissipation"])
    return np.max(np.abs(e[m] - e_ref)) / ref["energy"][0], np.max(np.abs(d[m] - d_ref)) / ref["dissipation"].max()


def test_initial_state_matches_reference(runs, reference):
    t, e, d = runs[64]
    assert e[0] == pytest.approx(reference["energy"][0], rel=1e-12)  # E0 = 1/8
    assert d[0] == pytest.approx(reference["dissipation"][0], rel=1e-4)  # 3 nu / 8 (reference rounds)


def test_resolved_laminar_phase_agrees(runs, reference):
    """Until t = 3 the vortex sheets are resolved at 64^3: E within 1e-4 E0, dissipation within 1 % of its peak."""
    de, dd = errors(runs[64], reference, 3.0)
    assert de < 1e-4 and dd < 0.01


def test_transition_converges_with_resolution(runs, reference):
    """Through transition (t <= 10) the errors of E and dissipation at least halve from 32^3 to 64^3."""
    e32, d32 = errors(runs[32], reference, 10.0)
    e64, d64 = errors(runs[64], reference, 10.0)
    assert e64 < 0.5 * e32 and d64 < 0.5 * d32


def test_energy_decay_is_the_dissipation(runs):
    """DNS without forcing: -dE/dt equals 2 nu Omega to the time-discretisation error."""
    t, e, d = runs[64]
    dedt = -np.gradient(e, t)
    inner = slice(2, -2)
    assert np.max(np.abs(dedt[inner] - d[inner])) < 0.01 * d.max()
