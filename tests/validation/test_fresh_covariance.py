"""A partner correlated with the fluid velocity of the instant, in a fluid seen that is smooth at short lags,
keeps more covariance than the linear-drag budget gives: the zero-dimensional experiment of
``scripts/csop_fresh_covariance.py`` (docs/stochastic.md, "Why CSOP-LFA keeps too much energy")."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[2] / "scripts"))
from csop_fresh_covariance import run  # noqa: E402

SMALL = {"particles": 10_000, "warm": 0.2, "time": 0.4}


def _shift(process, partner):
    """The partner's change of q_fp from the collision-free run, and its standard error (both [m^2/s^2])."""
    base = run(process, "none", "uniform", 5, **SMALL)
    r = run(process, partner, "uniform", 6, **SMALL)
    return r["q_fp"][0] - base["q_fp"][0], (r["q_fp"][1] ** 2 + base["q_fp"][1] ** 2) ** 0.5, base, r


def test_with_an_ornstein_uhlenbeck_fluid_seen_the_conditioned_partner_keeps_q_fp():
    """Exchangeable partner (drawn from the cloud's joint Gaussian given u_f): S_fp = 0, and with an OU fluid
    seen the budget is exact, so q_fp stays (within 4 standard errors of the block means)."""
    dq, se, _, r = _shift("ou", "fresh")
    assert abs(r["S_fp"][0]) < 4 * r["S_fp"][1] + 1e-12
    assert abs(dq) < 4 * se


@pytest.mark.parametrize("partner, excess", [("fresh", True), ("filtered", False)])
def test_with_a_smooth_fluid_seen_only_the_fresh_partner_adds_covariance(partner, excess):
    """Fluid seen with zero slope of its autocorrelation at zero lag (the same integral time): the partner
    conditioned on the present u_f raises q_fp with no collision source (S_fp about 0), by more than 3 % and
    6 standard errors; the partner conditioned on the drag-filtered fluid seen does not (4 standard errors)."""
    dq, se, base, r = _shift("smooth", partner)
    assert abs(r["S_fp"][0]) * 0.0198 < 0.005 * base["q_fp"][0]  # the source moves q_fp by < 0.5 %
    if excess:
        assert dq > 0.03 * base["q_fp"][0] and dq > 6 * se
    else:
        assert abs(dq) < 4 * se
