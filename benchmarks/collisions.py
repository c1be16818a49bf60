"""Cost of collisions per particle sub-step, against the collision-free push, all in one run.

    python benchmarks/collisions.py [--counts 625000 200000] [--steps 10] [--no-dps]

Case I particles (d_p = 656 um, rho_p = 25 kg/m^3) at the paper's counts
(625 000: volume fraction 0.044; 200 000: 0.014) in the 64^3 field of
``benchmarks/particles.py``, tricubic/Schiller-Naumann/Verlet push of dt_f / 10.

- DPS: one sub-step, then the detection and resolution of
  ``stocoll.collisions.dps``; prints the ratio to the push and collisions
  resolved per second.
- Stochastic models (SOP, CSOP x GFA, LFA; LFA with the local n_p at 625 000
  and the global one at 200 000, as the paper): one fluid step of 10 sub-steps
  in the fused push + collision kernel against the fused collision-free push
  of the same 10 sub-steps; prints the ratios and collisions per second.
"""

from __future__ import annotations

import argparse
import time


from stocoll.collisions.dps import collide_substep
from stocoll.particles import kernels as K
from stocoll.particles import volume_fraction

from limits import report as limits_report  # noqa: E402  (same directory)
from limits import triad_bandwidth  # noqa: E402
from particles import DT, D, L, case_cloud, field  # noqa: E402  (same directory)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--counts", type=int, nargs="+", default=[625_000, 200_000],
                    help="particle counts (the paper's cases: 625 000 at 0.044, 200 000 at 0.014)")
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--no-dps", action="store_true", help="only the stochastic models")
    ap.add_argument("--flatness", action="store_true",
                    help="DPS cost per particle at the fixed volume fraction 0.044 for 50 000 to 2 000 000 particles "
                         "(diameter scaled as N^(-1/3)); no stochastic models")
    args = ap.parse_args(argv)
    import numba

    from stocoll.simulation import _cpu_name

    print(f"machine: {_cpu_name()}, numba {numba.__version__}, {numba.get_num_threads()} threads")
    print(limits_report(triad_bandwidth()))
    u = field(64)
    if args.flatness:
        for count in (50_000, 200_000, 625_000, 2_000_000):
            measure(u, count, args.steps, diameter=D * (625_000 / count) ** (1 / 3))
        return
    for count in args.counts:
        if not args.no_dps:
            measure(u, count, args.steps)
        measure_stochastic(u, count, args.steps)


def measure(u, count: int, steps: int, diameter: float = D) -> None:
    D = diameter  # noqa: N806  (the module's D unless scaled for --flatness)
    c = case_cloud(u, count, D)
    alpha = volume_fraction(count, L, D)
    print(f"{c.count} particles, volume fraction {alpha:.4f}, sub-step {DT:g} s")

    def push():
        K.advance(c.x, c.v, c.uf, u, 64 / L, L, c.inv_tau_stokes, c.re_coef, DT, 1, K.TRICUBIC,
                  K.SCHILLER_NAUMANN, K.VERLET)

    push()
    collide_substep(c.x.copy(), c.x.copy(), c.v.copy(), D, L, DT)  # compile
    t_push = t_dps = 0.0
    collisions = 0
    for _ in range(steps):
        x0 = c.x.copy()
        t0 = time.perf_counter()
        push()
        t1 = time.perf_counter()
        r = collide_substep(x0, c.x, c.v, D, L, DT)
        t2 = time.perf_counter()
        t_push += t1 - t0
        t_dps += t2 - t1
        collisions += r["collisions"]
    n = steps
    print(f"  push (collision-free sub-step)  {t_push / n * 1e3:8.2f} ms")
    print(f"  DPS detection + resolution      {t_dps / n * 1e3:8.2f} ms")
    print(f"  DPS sub-step / push             {(t_push + t_dps) / t_push:8.2f}  (target: 3)")
    print(f"  collisions per sub-step         {collisions / n:8.1f}  ({collisions / t_dps:.3g} resolved per second)")
    print(f"  DPS per particle                {t_dps / n / c.count * 1e9:8.1f} ns   push per particle "
          f"{t_push / n / c.count * 1e9:6.1f} ns   (d_p = {D * 1e6:.0f} um)")


def measure_stochastic(u, count: int, steps: int) -> None:
    """Fluid steps (10 sub-steps) with each stochastic model against the collision-free push, same run."""
    from stocoll.collisions import COLLISION_MODELS
    from stocoll.kernels import NUMBA
    from stocoll.particles import StepContext

    substeps = 10
    density = "local" if count >= 400_000 else "global"
    c = case_cloud(u, count, D)
    state = (c.x.copy(), c.v.copy(), c.uf.copy())
    models = {}
    for model in ("sop", "csop"):
        for freq in ("gfa", "lfa"):
            name = f"{model}-{freq}"
            sc = COLLISION_MODELS[model](frequency=freq, number_density=density, r_fp=0.82, lagrangian_time=0.026,
                                         seed=3, stream=name)
            sc.bind(c, L, 64, DT * substeps, substeps)
            sc.initialize(c, NUMBA)
            models[name] = sc

    def advance(sc, step, time):
        c.collisions = sc
        return sum(r.count for r in c.advance(StepContext(u, 64 / L, L, DT, substeps, step, time, NUMBA)))

    def push():
        K.advance(c.x, c.v, c.uf, u, 64 / L, L, c.inv_tau_stokes, c.re_coef, DT, substeps, K.TRICUBIC,
                  K.SCHILLER_NAUMANN, K.VERLET)

    def reset():
        for a, b in zip((c.x, c.v, c.uf), state):
            a[...] = b

    push()
    for sc in models.values():
        advance(sc, 0, 0.0)  # compile
    times = {name: 0.0 for name in ("push", *models)}
    colls = dict.fromkeys(models, 0)
    for step in range(steps):  # interleaved, so drifts of the machine hit all alike
        reset()
        t0 = time.perf_counter()
        push()
        times["push"] += time.perf_counter() - t0
        for name, sc in models.items():
            reset()
            t0 = time.perf_counter()
            colls[name] += advance(sc, step + 1, (step + 1) * DT * substeps)
            times[name] += time.perf_counter() - t0
    tp = times["push"] / steps
    print(f"{count} particles, stochastic models ({density} n_p for the LFA), fluid step of {substeps} sub-steps")
    print(f"  push (collision-free, {substeps} sub-steps)  {tp * 1e3:8.2f} ms   "
          f"{count * substeps / tp / 1e6:6.1f} M particle sub-steps/s")
    targets = {"csop-gfa": 1.2, "csop-lfa": 1.5}
    for name in models:
        t = times[name] / steps
        tgt = f"  (target: {targets[name]})" if name in targets else ""
        print(f"  {name:9s} / push                   {t / tp:8.3f}{tgt}   {colls[name] / steps / t:.3g} "
              f"collisions per second, {colls[name] / steps / substeps:.0f} per sub-step")
    for freq in ("gfa", "lfa"):
        print(f"  csop-{freq} / sop-{freq}                 {times[f'csop-{freq}'] / times[f'sop-{freq}']:8.3f}"
              "  (target: within 15 %; the paper: 10 %)")


if __name__ == "__main__":
    main()
