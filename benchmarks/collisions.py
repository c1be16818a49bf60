"""Cost of collisions per particle sub-step, against the collision-free push, all in one run.

    python benchmarks/collisions.py [--counts 625000 200000] [--steps 10] [--no-dps]

Case I particles (d_p = 656 um, rho_p = 25 kg/m^3) at the paper's counts
(625 000: volume fraction 0.044; 200 000: 0.014) in the 64^3 field of
``benchmarks/particles.py``, tricubic/Schiller-Naumann/Verlet push of dt_f / 10.

- DPS: fluid steps of 10 sub-steps as the simulation runs them (push, contact
  search, resolution, the fluid seen at moved particles); prints the ratios to
  the fused collision-free push and to the push called per sub-step.
- Stochastic models (SOP, CSOP x GFA, LFA; LFA with the local n_p at 625 000
  and the global one at 200 000, as the paper; at 625 000 also the neighbour
  and pair models, the pairs also listed after every push and in subcells, the nearest pairs colliding
  after every second or fifth push, and CSOP conditioned on the
  fluid's state, csop-acceleration and csop-fluid-acceleration, the latter also with its residual correlated
  as a grid cell's neighbours' are): one fluid step of 10 sub-steps in the fused push +
  collision kernel (the pair model: a push and a pair pass per sub-step)
  against the fused collision-free push of the same 10 sub-steps; prints the
  ratios and collisions per second (a pair's collision counts twice: two
  particles collide).
"""

from __future__ import annotations

import argparse
import time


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
    """Fluid steps of 10 sub-steps with DPS (push, contact search and resolution, the fluid seen at the moved
    particles) against the collision-free push of the same 10 sub-steps (fused, and one call per sub-step as
    DPS pushes); interleaved, the best of ``steps``."""
    from stocoll.collisions import DeterministicCollisions
    from stocoll.kernels import NUMBA
    from stocoll.particles import StepContext

    D = diameter  # noqa: N806  (the module's D unless scaled for --flatness)
    substeps = 10
    c = case_cloud(u, count, D)
    alpha = volume_fraction(count, L, D)
    state = (c.x.copy(), c.v.copy(), c.uf.copy())
    frame = K.whole_frame(u.shape[1])
    up = K.point_major(u)
    models = {"dps": DeterministicCollisions()}

    def reset():
        for a, b in zip((c.x, c.v, c.uf), state):
            a[...] = b

    def push(n_calls, per_call):
        for _ in range(n_calls):
            K.advance(c.x, c.v, c.uf, up, frame, u.shape[1] / L, L, c.inv_tau_stokes, c.re_coef, DT, per_call,
                      K.TRICUBIC, K.SCHILLER_NAUMANN, K.VERLET, K.NO_GRAVITY, K.NO_IMPULSE)

    def advance(model, step):
        c.collisions = model
        return sum(r.count for r in c.advance(StepContext(u, u.shape[1] / L, L, DT, substeps, step, step * DT,
                                                          NUMBA)))

    runs = {"push, fused": lambda step: push(1, substeps), "push, per sub-step": lambda step: push(substeps, 1),
            **{name: (lambda step, m=m: advance(m, step)) for name, m in models.items()}}
    for name, run in runs.items():  # compile and warm
        reset()
        run(0)
    best = dict.fromkeys(runs, float("inf"))
    collisions = {}
    for step in range(1, steps + 1):
        for name, run in runs.items():
            reset()
            t0 = time.perf_counter()
            got = run(step)
            best[name] = min(best[name], time.perf_counter() - t0)
            if name in models:
                collisions[name] = got
    tp = best["push, fused"]
    print(f"{c.count} particles, volume fraction {alpha:.4f}, fluid step of {substeps} sub-steps of {DT:g} s "
          f"(best of {steps})")
    for name in runs:
        t = best[name]
        extra = f"   {collisions[name]} collisions" if name in collisions else ""
        print(f"  {name:26s} {t * 1e3:8.1f} ms   {t / tp:5.2f} x fused push   "
              f"{t / best['push, per sub-step']:5.2f} x push per sub-step{extra}")
    print(f"  DPS per particle and sub-step   {(best['dps'] - tp) / substeps / c.count * 1e9:6.1f} ns beyond the push "
          f"(d_p = {D * 1e6:.0f} um)")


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
    if density == "local":  # the real-partner models draw from the local cells only
        for kind in ("neighbour", "pairs"):
            sc = COLLISION_MODELS[kind](lagrangian_time=0.026, seed=3, stream=f"{kind}-lfa")
            sc.bind(c, L, 64, DT * substeps, substeps)
            sc.initialize(c, NUMBA)
            models[f"{kind}-lfa"] = sc
        # CSOP with the partner conditioned on the fluid velocity seen and its rate of change along the path,
        # or the fluid's own acceleration, and the latter with its residual correlated as a cell's neighbours'
        for kind, name, extra in (("csop-acceleration", "csop-acceleration-lfa", {}),
                                  ("csop-fluid-acceleration", "csop-fluid-acc-lfa", {}),
                                  ("csop-fluid-acceleration", "csop-fluid-acc-corr-lfa",
                                   {"residual_correlation": "cells"})):
            sc = COLLISION_MODELS[kind](lagrangian_time=0.026, seed=3, stream=name, **extra)
            sc.bind(c, L, 64, DT * substeps, substeps)
            sc.initialize(c, NUMBA)
            models[name] = sc
        # the pairs of the grid cells listed after every push, of the 2^3 subcells of each grid cell, and of
        # the grid cells listed after every push with each particle paired in turn with its nearest, or the
        # closest two first, and the nearest in turn colliding after every second or fifth push only (the
        # collision time step of 2 or 5 sub-steps, the linear acceptance)
        for name, extra in (("pairs-lfa-push", dict(lists="push")), ("pairs-lfa-sub2", dict(subcells=2)),
                            ("pairs-lfa-nearest", dict(lists="push", pairing="nearest")),
                            ("pairs-lfa-closest", dict(lists="push", pairing="closest")),
                            ("pairs-lfa-nearest-every2", dict(lists="push", pairing="nearest", collide_every=2,
                                                              acceptance="linear")),
                            ("pairs-lfa-nearest-every5", dict(lists="push", pairing="nearest", collide_every=5,
                                                              acceptance="linear"))):
            sc = COLLISION_MODELS["pairs"](lagrangian_time=0.026, seed=3, stream=name, **extra)
            sc.bind(c, L, 64, DT * substeps, substeps)
            sc.initialize(c, NUMBA)
            models[name] = sc

    def advance(sc, step, time):
        c.collisions = sc
        ctx = StepContext(u, 64 / L, L, DT, substeps, step, time, NUMBA)
        records = c.advance(ctx)
        sc.after_step(c, ctx)  # as the particle phase calls it after each fluid step
        # collisions of particles: a pair's collision is two (the real-partner pair model's records)
        return sc.participants * sum(r.count for r in records)

    frame = K.whole_frame(u.shape[1])
    up = K.point_major(u)

    def push():
        K.advance(c.x, c.v, c.uf, up, frame, 64 / L, L, c.inv_tau_stokes, c.re_coef, DT, substeps, K.TRICUBIC,
                  K.SCHILLER_NAUMANN, K.VERLET, K.NO_GRAVITY, K.NO_IMPULSE)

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
    targets = {"csop-gfa": 1.2, "csop-lfa": 1.5, "neighbour-lfa": 1.3, "pairs-lfa": 1.3, "pairs-lfa-push": 1.3,
               "pairs-lfa-sub2": 1.3, "pairs-lfa-nearest": 1.3, "pairs-lfa-closest": 1.3,
               "pairs-lfa-nearest-every2": 1.3, "pairs-lfa-nearest-every5": 1.3,
               "csop-acceleration-lfa": 1.3, "csop-fluid-acc-lfa": 1.3, "csop-fluid-acc-corr-lfa": 1.3}
    for name in models:
        t = times[name] / steps
        tgt = f"  (target: {targets[name]})" if name in targets else ""
        print(f"  {name:14s} / push                   {t / tp:8.3f}{tgt}   {colls[name] / steps / t:.3g} "
              f"collisions per second, {colls[name] / steps / substeps:.0f} per sub-step")
    for freq in ("gfa", "lfa"):
        print(f"  csop-{freq} / sop-{freq}                 {times[f'csop-{freq}'] / times[f'sop-{freq}']:8.3f}"
              "  (target: within 15 %; the paper: 10 %)")


if __name__ == "__main__":
    main()
