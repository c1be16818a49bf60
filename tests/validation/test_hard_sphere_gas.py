"""Hard-sphere gas in the periodic box without fluid: the DPS engine against kinetic theory.

Enskog: collision frequency per particle ``f = 4 sqrt(pi) g0 d^2 n sigma`` (``sigma^2`` the
per-component velocity variance, Maxwellian), with the Carnahan–Starling
``g0 = (1 - alpha/2) / (1 - alpha)^3``. Haff: with restitution ``e`` the
granular temperature decays as ``T0 / (1 + t/tau_H)^2``, ``tau_H = 6 / ((1 - e^2) f(T0))``.
"""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from stocoll.collisions.dps import collide_substep
from stocoll.particles import random_positions

L, D = 1.0, 0.02


def gas(alpha, seed):
    n = int(round(alpha * L**3 / (np.pi * D**3 / 6)))
    x = random_positions(n, L, D, seed=seed)
    v = np.random.default_rng(seed).standard_normal((3, n))
    v -= v.mean(axis=1, keepdims=True)
    return x, v


def enskog(alpha, n, sigma):
    g0 = (1 - alpha / 2) / (1 - alpha) ** 3
    return 4 * np.sqrt(np.pi) * g0 * D**2 * (n / L**3) * sigma


def run(x, v, dt, steps, e=1.0):
    count = 0
    temps = []
    for _ in range(steps):
        x1 = (x + v * dt) % L
        count += collide_substep(x, x1, v, D, L, dt, restitution=e)["collisions"]
        x = x1
        temps.append(np.mean(v * v))
    return x, v, count, np.array(temps)


@pytest.mark.parametrize("alpha", [0.014, 0.044])
def test_collision_frequency_is_enskogs(alpha):
    x, v = gas(alpha, seed=1)
    n = x.shape[1]
    e0, p0 = np.sum(v * v), v.sum(axis=1)
    sigma = np.sqrt(np.mean(v * v))
    dt = 0.02 * D / sigma  # 2 % of a diameter per step at the rms speed
    steps = 400 if alpha > 0.02 else 800
    x, v, count, _ = run(x, v, dt, steps)
    f = 2 * count / (n * steps * dt)
    # Poisson error of the count, 1/sqrt(collisions); 3 sigma
    assert f == pytest.approx(enskog(alpha, n, sigma), rel=3 / np.sqrt(count))
    assert np.sum(v * v) == pytest.approx(e0, rel=1e-12)  # energy exactly conserved (e_c = 1)
    np.testing.assert_allclose(v.sum(axis=1), p0, atol=1e-10)  # momentum
    dist, _ = cKDTree(x.T, boxsize=L).query(x.T, k=2)
    assert dist[:, 1].min() > D * (1 - 1e-9)  # no overlap survives


def test_velocity_distribution_relaxes_to_maxwellian():
    """From uniform velocities (kurtosis 1.8) elastic collisions lead to the Maxwellian (kurtosis 3)."""
    x, _ = gas(0.044, seed=2)
    n = x.shape[1]
    v = np.random.default_rng(5).uniform(-np.sqrt(3), np.sqrt(3), (3, n))
    v -= v.mean(axis=1, keepdims=True)
    x, v, count, _ = run(x, v, 0.02 * D, 400)
    assert 2 * count / n > 5  # each particle collided about five times or more
    z = (v / np.sqrt(np.mean(v * v, axis=1, keepdims=True))).ravel()
    # kurtosis of a Gaussian is 3; its sampling std is sqrt(24 / N)
    assert np.mean(z**4) == pytest.approx(3.0, abs=4 * np.sqrt(24 / z.size))


def test_haff_cooling_law():
    alpha, e = 0.044, 0.9
    x, v = gas(alpha, seed=3)
    n = x.shape[1]
    t0 = np.mean(v * v)
    f0 = enskog(alpha, n, np.sqrt(t0))
    tau_h = 6.0 / ((1 - e**2) * f0)
    dt = 0.02 * D / np.sqrt(t0)
    steps = int(0.5 * tau_h / dt)
    _, v, count, temps = run(x, v, dt, steps, e=e)
    t = dt * np.arange(1, steps + 1)
    haff = t0 / (1 + t / tau_h) ** 2
    # the temperature is a sum over ~1e4 particles and ~1e4 collisions: a few per cent at most
    np.testing.assert_allclose(temps[::50], haff[::50], rtol=0.03)
    assert temps[-1] / t0 == pytest.approx(1 / 1.5**2, rel=0.03)


def test_pair_crossing_inside_one_substep_collides():
    """Two spheres that would pass through each other within one sub-step are found and bounce."""
    x0 = np.array([[0.40, 0.46], [0.5, 0.5], [0.5, 0.5]])
    v = np.array([[10.0, -10.0], [0.0, 0.0], [0.0, 0.0]])
    dt = 0.01  # 0.1 each: they would swap places
    x1 = (x0 + v * dt) % L
    r = collide_substep(x0, x1, v, D, L, dt)
    assert r["collisions"] == 1
    np.testing.assert_allclose(v[0], [-10.0, 10.0])
    assert x1[0, 0] < x1[0, 1] and x1[0, 1] - x1[0, 0] >= D  # bounced back, not through
    # contact at |x2 - x1| = d: (0.06 - 0.02) / 20 = 2e-3
    assert r["t"][0] == pytest.approx(0.002)


def test_collision_across_the_periodic_boundary():
    x0 = np.array([[0.995, 0.025], [0.5, 0.5], [0.5, 0.5]])  # 0.03 apart through x = 0
    v = np.array([[1.0, -1.0], [0.0, 0.0], [0.0, 0.0]])
    dt = 0.01
    x1 = (x0 + v * dt) % L
    r = collide_substep(x0, x1, v, D, L, dt)
    assert r["collisions"] == 1 and r["t"][0] == pytest.approx(0.005)
    np.testing.assert_allclose(v[0], [-1.0, 1.0])
    np.testing.assert_allclose(r["k"][:, 0], [1.0, 0.0, 0.0])  # normal from 1 to 2 through the boundary


def test_chain_of_collisions_in_one_substep():
    """Newton's cradle: a moving sphere hits a row of touching-close ones; the momentum runs to the end."""
    x0 = np.array([[0.30, 0.3205, 0.341, 0.3615], [0.5] * 4, [0.5] * 4])
    v = np.array([[1.0, 0.0, 0.0, 0.0], [0.0] * 4, [0.0] * 4])
    dt = 0.002
    x1 = (x0 + v * dt) % L
    r = collide_substep(x0, x1, v, D, L, dt)
    assert r["collisions"] == 3
    np.testing.assert_allclose(v[0], [0.0, 0.0, 0.0, 1.0], atol=1e-12)
    assert np.all(np.diff(x1[0]) >= D * (1 - 1e-9))


def test_search_after_a_collision_reaches_beyond_the_neighbouring_cells():
    """A collision can speed a particle up beyond the sub-step's fastest (here by sqrt(2)), so the partners it
    meets after may start beyond the neighbouring cells of the scan: A hits B so that B leaves along x with all
    of the pair's energy, and meets C, which starts two cells further on; at rest, lattice fillers make the box's
    cells small enough for that."""
    from stocoll.collisions import dps
    from stocoll.collisions.dps import worst_overlap

    speed, dt = 1.0, 0.25 * D  # every particle's path is a quarter diameter: cells of at least 1.5 d
    lattice = (np.indices((20, 20, 20)).reshape(3, -1) + 0.5) * 0.05
    fillers = lattice[:, np.max(np.abs(lattice - 0.5), axis=0) > 0.1]
    nc = dps.cells_per_side(L, D, speed * dt, fillers.shape[1] + 3)
    side = L / nc
    k = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
    b = np.array([(nc // 2 + 1) * side - 0.01 * D, 0.5, 0.5])  # at the far face of its cell along x
    a = b - 1.001 * D * k
    c = b + np.array([1.56 * D, 0.0, 0.0])  # two cells beyond B's along x
    assert int(c[0] / side) == int(b[0] / side) + 2 and dps.research_cells(L, nc, D, speed * dt) == 2
    x0 = np.concatenate([np.stack([a, b, c], axis=1), fillers], axis=1)
    v = np.zeros_like(x0)
    v[:, 0] = speed * k
    v[:, 1] = speed * np.array([1.0, -1.0, 0.0]) / np.sqrt(2.0)
    v[:, 2] = [-speed, 0.0, 0.0]
    x1 = (x0 + v * dt) % L
    r = collide_substep(x0, x1, v, D, L, dt)
    assert r["candidates"] == 1 and r["collisions"] == 2  # A with B found by the scan, B with C after
    # B left A at sqrt(2) times the speed, nearly head-on into C: C leaves with B's speed, B with C's
    assert np.sum(v[:, 2] ** 2) == pytest.approx(2.0 * speed**2, rel=1e-4)
    assert v[0, 1] == pytest.approx(-speed, rel=1e-4)
    assert worst_overlap(x1, D, L) == 0.0


def test_outcome_does_not_depend_on_the_cells_size(monkeypatch):
    """The scan's cells hold the pairs whose straight paths touch, the search after a collision reaches further
    (several cells): a dense gas over sub-steps with chains of collisions ends the same, to the last bit, as with
    cells three times as wide, where both fit in the neighbouring cells."""
    from stocoll.collisions import dps

    x, v = gas(0.2, 5)
    dt = 0.15 * D / 4.0  # the fastest particle crosses about a sixth of a diameter: chains within sub-steps
    runs = []
    real = dps.cells_per_side
    for widen in (1, 3):
        monkeypatch.setattr(dps, "cells_per_side", lambda *a, **k: max(3, real(*a, **k) // widen))
        xa, va = x.copy(), v.copy()
        collisions, reaches = 0, set()
        for _ in range(4):
            x1 = (xa + va * dt) % L
            smax = float(np.sqrt(np.max(np.sum((va * dt) ** 2, axis=0))))
            nc = dps.cells_per_side(L, D, smax, xa.shape[1])
            reaches.add(dps.research_cells(L, nc, D, smax))
            r = collide_substep(xa, x1, va, D, L, dt)
            collisions += r["collisions"]
            assert r["collisions"] > r["candidates"]  # collisions found by the searches after a collision
            xa = x1
        runs.append((xa, va, collisions, reaches))
    (x_small, v_small, c_small, reach_small), (x_wide, v_wide, c_wide, reach_wide) = runs
    assert reach_small == {2} and reach_wide == {1}
    assert c_small == c_wide > 1000
    assert np.array_equal(x_small, x_wide) and np.array_equal(v_small, v_wide)


def test_collision_statistics_of_a_maxwellian_gas():
    """Molecular chaos: impact points uniform on the cross-section ((b/d)^2 uniform); partners drawn with
    weight |v1 - v2| from independent Maxwellians, which gives R_pp = -1/7 exactly (V = (v1+v2)/2 and
    w = v1 - v2 are independent: <V^2> = 3/2 sigma^2, <w^2>_|w| = 8 sigma^2), the collision-weighted mean
    relative speed 1.5 sqrt(pi) sigma, and a mean angle computed here by weighted sampling."""
    from scipy.stats import chisquare

    from stocoll.statistics.collisions import CollisionStatistics

    x, v = gas(0.044, seed=4)
    sigma = np.sqrt(np.mean(v * v))
    dt = 0.02 * D / sigma
    cs = CollisionStatistics()
    for _ in range(150):
        x1 = (x + v * dt) % L
        rec = collide_substep(x, x1, v, D, L, dt)
        cs.add(rec, np.zeros_like(v))
        x = x1
    n_coll = cs.total
    assert n_coll > 5000
    assert chisquare(cs.h_b2).pvalue > 1e-3  # uniform (b/d)^2
    s = cs.compute(x.shape[1], 150 * dt, L**3, D, 1.5 * sigma**2, 0.0)
    err = 4 / np.sqrt(n_coll)
    assert s["r_pp"] == pytest.approx(-1 / 7, abs=err)
    assert s["mean_relative_velocity"] == pytest.approx(1.5 * np.sqrt(np.pi) * sigma, rel=0.35 * err)
    rng = np.random.default_rng(0)
    a, b = rng.standard_normal((2, 3, 1_000_000))
    wgt = np.linalg.norm(a - b, axis=0)
    ang = np.arccos(np.sum(a * b, axis=0) / (np.linalg.norm(a, axis=0) * np.linalg.norm(b, axis=0)))
    assert s["mean_collision_angle"] == pytest.approx(np.sum(wgt * ang) / np.sum(wgt), abs=0.7 * err)
    # elastic pairs keep the energy: the collisions' source of q_p^2 is zero to rounding
    assert abs(s["collision_source_qp2"]) < 1e-12 * s["collision_frequency"] * sigma**2


def test_collision_budget_is_the_change_of_the_energy():
    """The q_p^2 budget of the collision records of an inelastic gas is the energy the collisions took:
    summed over every recorded participant, ``d|v|^2`` equals the change of ``sum |v|^2`` (free flight keeps
    it otherwise), and its rate is ``-(1 - e^2)/4 <(w.k)^2>`` per collision of either partner."""
    from stocoll.statistics.collisions import CollisionStatistics

    e = 0.8
    x, v = gas(0.044, seed=6)
    sigma = np.sqrt(np.mean(v * v))
    dt = 0.02 * D / sigma
    cs = CollisionStatistics()
    e0 = np.sum(v * v)
    wk2 = []
    for _ in range(40):
        x1 = (x + v * dt) % L
        rec = collide_substep(x, x1, v, D, L, dt, restitution=e)
        cs.add_records(rec["v1"], rec["v2"], rec["k"], np.zeros_like(rec["v1"]), np.zeros_like(rec["v2"]),
                       rec["collisions"], factors=np.full((2, 1), 0.5 * (1 + e)))
        wk2.append(np.sum((rec["v1"] - rec["v2"]) * rec["k"], axis=0) ** 2)
        x = x1
    assert cs.total > 1000 and cs.budget[2] == 2 * cs.total
    assert cs.budget[1] == pytest.approx(np.sum(v * v) - e0, rel=1e-9)
    assert cs.budget[1] / cs.budget[2] == pytest.approx(-(1 - e**2) / 4 * np.mean(np.concatenate(wk2)), rel=1e-9)


@pytest.mark.parametrize("n,length,speed,sizes", [(2000, 1.0, 0.5, 1), (60, 0.1, 2.0, 1), (2000, 1.0, 0.5, 2)])
def test_contact_search_finds_every_pair_once_against_brute_force(n, length, speed, sizes):
    """The cell-sorted half-shell search against all n^2 pairs (the second case has 3 cells per side; the third
    mixes diameters d and d/2, each pair touching at the mean of its two)."""
    from stocoll.collisions import dps

    d = 0.02
    rng = np.random.default_rng(7)
    diameters = d if sizes == 1 else np.where(rng.random(n) < 0.5, d, d / 2)
    x0 = rng.random((3, n)) * length
    dt = 0.01
    x1 = (x0 + speed * rng.standard_normal((3, n)) * dt) % length
    ws = dps.Workspace().ensure(n)
    smax = dps.path_velocity(x0, x1, dt, length, ws.u)
    nc = dps.cells_per_side(length, d, smax)
    ws.cells(nc)
    ws.radius[:] = 0.5 * np.asarray(diameters)
    dps.sort_cells(x0, ws.u, ws.radius, length, nc, ws.cell, ws.start, ws.order, ws.sp, 2)
    counts = np.zeros(n, dtype=np.int64)
    big = 64
    ev_t, ev_q = np.empty(n * big), np.empty(n * big, dtype=np.int64)
    dps._scan_sorted(ws.sp, ws.order, ws.start, length, dt, nc, counts, ev_t, ev_q, True,
                     np.arange(n, dtype=np.int64) * big)
    found = {}
    for p in range(n):
        for e in range(counts[p]):
            pair = tuple(sorted((p, int(ev_q[p * big + e]))))
            assert pair not in found  # each pair once
            found[pair] = ev_t[p * big + e]
    # brute force, vectorised: first root of |r + w t| = d in [0, dt] for approaching pairs
    p, q = np.triu_indices(n, 1)
    r = x0[:, q] - x0[:, p]
    r -= length * np.rint(r / length)
    w = ws.u[:, q] - ws.u[:, p]
    dist = ws.radius[p] + ws.radius[q]
    b, c, a = np.sum(r * w, axis=0), np.sum(r * r, axis=0) - dist * dist, np.sum(w * w, axis=0)
    disc = b * b - a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(c <= 0, 0.0, c / (-b + np.sqrt(np.maximum(disc, 0))))
    hit = (b < 0) & (disc >= 0) & (t <= dt)
    expected = {(int(i), int(j)): float(tt) for i, j, tt in zip(p[hit], q[hit], t[hit])}
    assert nc >= 3 and len(expected) > 5
    assert found.keys() == expected.keys()
    assert all(found[k] == pytest.approx(expected[k], abs=1e-15) for k in expected)


def test_inelastic_collapse_stops_with_a_clear_error():
    """Perfectly inelastic spheres in a turbulent cloud cluster and collide without end within one sub-step: the
    engine stops with a message instead of hanging; the config refuses such restitutions before any work."""
    from stocoll.collisions.dps import InelasticCollapse
    from stocoll.config import ConfigError, load_config
    from stocoll.simulation import Simulation

    sim = Simulation(load_config("smoke", ["run.stop_steps=12"]), write=False)
    sim.particles["colliding"].collisions.restitution = 0.0  # past the config's check, from Python
    with pytest.raises(InelasticCollapse, match="inelastic collapse"):
        sim.run(progress=False)
    with pytest.raises(ConfigError, match=r"restitution = 0.05 with deterministic collisions.*inelastic collapse"):
        load_config("smoke", ["particles.2.restitution=0.05"])
