"""
The collision models in your own code, on NumPy arrays
======================================================

stocoll's collision models inside your own Euler–Lagrange loop.

Your code owns the particles and the flow; here a synthetic frozen flow (a
few random Fourier modes, divergence-free) and a Stokes-drag push stand in
for it. Each sub-step, stocoll resolves the collisions of two copies of the
same particles: deterministic hard spheres (``dps_substep``) and CSOP with
the global frequency algorithm (``StochasticCollider``). The script prints
both collision frequencies beside kinetic theory (Eq. 45).

Run it::

    python examples/collisions_from_numpy.py [--particles 20000] [--steps 40]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from stocoll.collide import StochasticCollider, dps_substep

L = 0.128           # box side [m]
D = 6.56e-4         # particle diameter [m]
TAU_P = 0.02        # particle response time [s]
DT = 6.75e-5        # sub-step [s]


def synthetic_flow(seed: int = 1, modes: int = 12, u_rms: float = 0.3):
    """A frozen divergence-free velocity ``u(x) = sum_m a_m cos(k_m . x + phi_m)`` with ``a_m . k_m = 0``."""
    rng = np.random.default_rng(seed)
    k = 2 * np.pi / L * rng.integers(-3, 4, size=(modes, 3))
    k[np.all(k == 0, axis=1)] = [2 * np.pi / L, 0, 0]
    a = rng.standard_normal((modes, 3))
    a -= (np.sum(a * k, axis=1) / np.sum(k * k, axis=1))[:, None] * k  # a_m perpendicular to k_m
    a *= u_rms / math.sqrt(np.sum(a * a) / (2 * 3))
    phase = rng.uniform(0, 2 * np.pi, modes)

    def u(x):  # x (3, n) -> (3, n)
        return (a.T[:, :, None] * np.cos(k @ x + phase[:, None])[None]).sum(axis=1)

    return u


def push(x, v, u, dt):
    """Your integrator: exact Stokes relaxation towards the fluid seen, frozen over the sub-step."""
    uf = u(x)
    e = math.exp(-dt / TAU_P)
    x1 = (x + uf * dt + (v - uf) * TAU_P * (1 - e)) % L
    return x1, uf + (v - uf) * e


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--particles", type=int, default=20_000)
    ap.add_argument("--steps", type=int, default=40)
    args = ap.parse_args(argv)
    n = args.particles
    rng = np.random.default_rng(2)
    u = synthetic_flow()
    x = rng.uniform(0, L, (3, n))
    uf = u(x)
    v = 0.8 * uf + 0.6 * uf.std() * rng.standard_normal((3, n))  # correlated with the fluid: R_fp ~ 0.8
    xs, vs = x.copy(), v.copy()
    csop = StochasticCollider("csop", frequency="gfa", diameter=D, box_length=L, cell_size=L / 32, dt=DT,
                              response_time=TAU_P, rpp_model="sommerfeld", lagrangian_time=0.026, seed=3)
    counts = {"dps": 0, "csop-gfa": 0}
    model_rates = []
    for step in range(args.steps):
        x1, v1 = push(x, v, u, DT)                    # deterministic hard spheres on one copy
        x, v, rec = dps_substep(x, x1, v1, diameter=D, box_length=L, dt=DT)
        counts["dps"] += 2 * rec["collisions"]        # two real particles per collision
        xs, vs = push(xs, vs, u, DT)                   # CSOP on the other
        vs, rec = csop(xs, vs, u(xs), step=step)
        counts["csop-gfa"] += rec.count
        model_rates.append(csop.inputs["model_frequency_gfa"])  # the GFA's f_c (Eq. 45 with its inputs)
    time = args.steps * DT
    sigma_p = math.sqrt(np.mean(v * v))
    n_p = (n - 1) / L**3
    eq45 = 4 * math.sqrt(math.pi) * D**2 * n_p * sigma_p * math.sqrt(1 - csop.inputs["model_r_fp"] ** 2)
    rates = {k: c / (n * time) for k, c in counts.items()}
    print(f"{n} particles, {args.steps} sub-steps of {DT:g} s; R_fp = {csop.inputs['model_r_fp']:.3f}")
    for k, f in rates.items():
        print(f"  {k:9s} collision frequency {f:8.3f} 1/s  ({counts[k]} particle collisions)")
    print(f"  Eq. 45 (g0 = 1), DPS copy's sigma_p   {eq45:8.3f} 1/s")
    print(f"  Eq. 45 with the CSOP model's inputs   {np.mean(model_rates):8.3f} 1/s (what the GFA draws with)")
    return {"rates": rates, "eq45": eq45, "counts": counts, "gfa_frequency": float(np.mean(model_rates)), "dt": DT}


if __name__ == "__main__":
    main()
