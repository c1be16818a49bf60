"""The paper's forced flow (hit preset) at a CI-affordable 32^3: the controller and the energy budget.

The 64^3 run of the preset itself, with Table 1 beside it, is in docs/fluid.md.
"""

import numpy as np
import pytest

from stocoll.config import load_config
from stocoll.simulation import Simulation


@pytest.fixture(scope="module")
def hit32():
    cfg = load_config("hit", ["numerics.grid_points=32", "run.stop_time=0.6", "output.statistics=2",
                              "numerics.fft_planner=\"estimate\""])
    sim = Simulation(cfg, write=False)
    sim.run(progress=False)
    t = np.asarray(sim.series.time)
    steady = t >= 0.2  # about 8 T_E of spin-up
    return {k: sim.series.column(k)[steady] for k in sim.series.variables}


def test_triggered_forcing_holds_q_f2_within_two_percent(hit32):
    q = hit32["q_f2"]
    assert abs(q.mean() / 0.135 - 1) < 0.02
    assert q.std() / q.mean() < 0.01  # the controller's gain is 1/dt: fluctuations are small


def test_energy_budget_closes(hit32):
    """In the statistically steady state the forcing power equals the total (resolved + sub-grid) dissipation.

    d<q>/dt over the window is ~1e-4 of eps here; the time-discrete sampling of the two terms differs at
    O(dt / T_E) ~ 3 % of their fluctuation, so 0.5 % of eps is a margin of several standard errors.
    """
    inj, eps = hit32["injection"], hit32["eps"]
    assert inj.mean() == pytest.approx(eps.mean(), rel=0.005)
    assert np.all(hit32["eps_sgs"] > 0) and np.all(hit32["eps_res"] > 0)


def test_flow_is_solenoidal_and_stable(hit32):
    assert np.all(hit32["max_divergence"] < 1e-9)
    assert np.all(hit32["cfl"] < 0.88)  # below the RK3 bound
