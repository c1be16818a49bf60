"""Pair statistics (g(r), <|w_r|>, the collision kernel) and the impact-point map against theory.

- Ballistic particles (uniform positions, overlaps allowed, independent Gaussian velocities of per-component
  variance sigma^2): g(r) = 1 at every r, and w_r ~ N(0, 2 sigma^2) so <|w_r|> = 2 sigma / sqrt(pi).
- An elastic hard-sphere gas (DPS, no fluid): g at contact is Carnahan-Starling's, and the kinetic collision
  kernel gives the measured collision rate, f = n Gamma, Gamma = 2 pi d^2 g(d) <|w_r|>(d).
- The 2-D map of impact points on the collision plane is uniform on the unit disk for a hard-sphere gas.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from stocoll.collisions.dps import collide_substep
from stocoll.particles import ParticleCloud
from stocoll.statistics.collisions import IMPACT_EDGES, CollisionStatistics
from stocoll.statistics.pairs import CONTACT_BIN, R_EDGES, PairStatistics

sys.path.insert(0, str(Path(__file__).parent))
from test_hard_sphere_gas import D, L, gas  # noqa: E402


def as_cloud(x, v):
    n = x.shape[1]
    return ParticleCloud(x=x, v=v, uf=np.zeros_like(v), ids=np.arange(n), diameter=D, density=1.0)


def test_ballistic_particles_have_g_one_and_gaussian_radial_velocity():
    rng = np.random.default_rng(7)
    n = 20_000
    x = rng.uniform(0, L, (3, n))
    v = rng.standard_normal((3, n))
    ps = PairStatistics(D, L, reference=n)
    ps.sample(as_cloud(x, v), 0.0)
    g = ps.g()
    shell = 4 / 3 * math.pi * np.diff((R_EDGES * D) ** 3)
    expected = ps.density * shell  # pairs per bin for g = 1
    ok = expected > 100
    # each pair is counted from both of its particles: the count's variance is twice Poisson's; 4 sigma
    assert np.all(np.abs(g[ok] - 1) < 4 * np.sqrt(2 / expected[ok])), g[ok]
    wr = ps.mean_wr()[CONTACT_BIN]
    pairs = ps.counts[CONTACT_BIN] / 2
    sigma_abs = math.sqrt(2 * (1 - 2 / math.pi))  # std of |w_r| for w_r ~ N(0, 2)
    assert wr == pytest.approx(2 / math.sqrt(math.pi), abs=4 * sigma_abs / math.sqrt(pairs))


def test_hard_sphere_gas_contact_value_and_kernel_give_the_collision_rate():
    alpha = 0.044
    x, v = gas(alpha, seed=6)
    n = x.shape[1]
    sigma = math.sqrt(np.mean(v * v))
    dt = 0.02 * D / sigma
    ps = PairStatistics(D, L, reference=n)
    count = 0
    for step in range(500):
        x1 = (x + v * dt) % L
        c = collide_substep(x, x1, v, D, L, dt)["collisions"]
        x = x1
        if step >= 100:  # from random sequential addition to the gas's own structure first
            count += c
            if step % 10 == 0:
                ps.sample(as_cloud(x, v), 0.0)
    out = ps.compute(n)
    g0 = (1 - alpha / 2) / (1 - alpha) ** 3
    pairs = ps.counts[CONTACT_BIN] / 2
    # the bin [d, 1.05 d) lies below contact by the slope of g: to first order in alpha (virial),
    # g(r) = 1 + alpha (4 + r/d)(2 - r/d)^2 / 2, 0.11 alpha lower at the bin centre than at contact
    bias = 0.112 * alpha
    assert out["g_contact"] == pytest.approx(g0 - bias, abs=4 * math.sqrt(2 / pairs) * g0), (out, g0)
    f = 2 * count / (n * 400 * dt)
    err = 4 * math.sqrt(1 / count + 2 / pairs) + bias
    assert out["collision_frequency_kernel"] == pytest.approx(f, rel=err), (out, f)


def test_impact_points_of_a_hard_sphere_gas_are_uniform_on_the_disk():
    x, v = gas(0.044, seed=4)
    sigma = math.sqrt(np.mean(v * v))
    dt = 0.02 * D / sigma
    cs = CollisionStatistics(2)
    uf = np.zeros_like(v)
    for _ in range(400):
        x1 = (x + v * dt) % L
        rec = collide_substep(x, x1, v, D, L, dt)
        if rec["collisions"]:
            cs.add(rec, uf)
        x = x1
    h = cs.h_impact.astype(float) / 2  # each pair entered with both labellings
    c = 0.5 * (IMPACT_EDGES[1:] + IMPACT_EDGES[:-1])
    e = IMPACT_EDGES[1] - IMPACT_EDGES[0]
    X, Y = np.meshgrid(c, c, indexing="ij")
    inside = (np.abs(X) + e / 2) ** 2 + (np.abs(Y) + e / 2) ** 2 <= 1  # bins wholly inside the disk
    obs = h[inside]
    expected = obs.sum() / inside.sum()
    chi2 = float(np.sum((obs - expected) ** 2 / expected))
    assert stats.chi2.sf(chi2, inside.sum() - 1) > 1e-3, chi2 / (inside.sum() - 1)
    # no gradient along either tangent (the labelling bias showed as <k.t1> = 0.135 d_p)
    assert abs(np.sum(h * X) / h.sum()) < 4 * 0.5 / math.sqrt(h.sum())
    assert abs(np.sum(h * Y) / h.sum()) < 4 * 0.5 / math.sqrt(h.sum())
