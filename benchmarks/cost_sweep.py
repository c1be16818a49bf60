"""Cost per fluid iteration against the particle count for DPS, SOP and CSOP (the paper's Fig. 6).

    python benchmarks/cost_sweep.py [--counts 50000 100000 200000 400000 625000] [--steps 3]
        [--out docs/validation/cost_sweep.json]

Case I particles in the fixed box of the paper (so the volume fraction grows
with the count, as in a sweep of the paper's kind), the 64^3 field of
``benchmarks/particles.py``, tricubic/Schiller-Naumann/Verlet, one fluid step
= 10 sub-steps: collision-free push, DPS (push + contact search and resolution
every sub-step), and the stochastic models in the fused kernel. Prints the
table and writes it as JSON for ``stocoll report`` (Fig. 6).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from stocoll.collisions import COLLISION_MODELS
from stocoll.collisions.dps import Workspace, collide_substep
from stocoll.kernels import NUMBA
from stocoll.particles import StepContext
from stocoll.particles import kernels as K

from limits import report as limits_report  # noqa: E402  (same directory)
from limits import triad_bandwidth  # noqa: E402
from particles import DT, D, L, case_cloud, field  # noqa: E402  (same directory)

SUBSTEPS = 10
MODELS = ("none", "dps", "sop-lfa", "sop-gfa", "csop-lfa", "csop-gfa")


def sweep(u, count: int, steps: int, length: float = L, models=MODELS) -> dict[str, float]:
    """Seconds per fluid step (``SUBSTEPS`` sub-steps) of each of ``models`` for ``count`` case-I particles in the
    box of side ``length`` with the grid velocity ``u`` (3, n, n, n); the models interleaved over ``steps``."""
    n = u.shape[1]
    up = K.point_major(u)
    c = case_cloud(u, count, D, length)
    state = (c.x.copy(), c.v.copy(), c.uf.copy())
    ws = Workspace()

    def reset():
        for a, b in zip((c.x, c.v, c.uf), state):
            a[...] = b

    def none_step(step):
        K.advance(c.x, c.v, c.uf, up, K.whole_frame(n), n / length, length, c.inv_tau_stokes, c.re_coef, DT,
                  SUBSTEPS, K.TRICUBIC, K.SCHILLER_NAUMANN, K.VERLET, K.NO_GRAVITY, K.NO_IMPULSE)

    def dps_step(step):
        for _ in range(SUBSTEPS):
            w = ws.ensure(c.count)
            np.copyto(w.x0, c.x)
            K.advance(c.x, c.v, c.uf, up, K.whole_frame(n), n / length, length, c.inv_tau_stokes, c.re_coef, DT, 1,
                      K.TRICUBIC, K.SCHILLER_NAUMANN, K.VERLET, K.NO_GRAVITY, K.NO_IMPULSE)
            collide_substep(w.x0, c.x, c.v, D, length, DT, workspace=w)

    runners = {"none": none_step, "dps": dps_step}
    runners = {m: runners[m] for m in models if m in runners}
    for model in models:
        if model in runners:
            continue
        kind, freq = model.split("-")
        sc = COLLISION_MODELS[kind](frequency=freq, number_density="local", r_fp=0.82, lagrangian_time=0.026, seed=3,
                                    stream=model)
        sc.bind(c, length, n, DT * SUBSTEPS, SUBSTEPS)
        sc.initialize(c, NUMBA)

        def stochastic_step(step, sc=sc):
            c.collisions = sc
            c.advance(StepContext(u, n / length, length, DT, SUBSTEPS, step + 1, 1.0, NUMBA))

        runners[model] = stochastic_step
    for f in runners.values():  # compile
        reset()
        f(0)
    times = dict.fromkeys(runners, 0.0)
    for step in range(steps):  # interleaved: machine drifts hit every model alike
        for name, f in runners.items():
            reset()
            t0 = time.perf_counter()
            f(step)
            times[name] += time.perf_counter() - t0
    return {k: v / steps for k, v in times.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--counts", type=int, nargs="+", default=[50_000, 100_000, 200_000, 400_000, 625_000])
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--out", type=Path, default=Path("docs/validation/cost_sweep.json"))
    args = ap.parse_args(argv)
    import numba

    from stocoll.simulation import _cpu_name

    machine = f"{_cpu_name()}, {numba.get_num_threads()} threads"
    print(f"machine: {machine}, numba {numba.__version__}")
    print(limits_report(triad_bandwidth()))
    u = field(64)
    result = {"counts": args.counts, "machine": machine, "substeps": SUBSTEPS,
              "seconds_per_iteration": {m: [] for m in MODELS}}
    print(f"{'particles':>10s}" + "".join(f"{m:>10s}" for m in MODELS) + "   [s per fluid step]")
    for n in args.counts:
        t = sweep(u, n, args.steps)
        for m in MODELS:
            result["seconds_per_iteration"][m].append(t[m])
        print(f"{n:10d}" + "".join(f"{t[m]:10.3f}" for m in MODELS)
              + f"   DPS/CSOP-LFA {t['dps'] / t['csop-lfa']:.2f}, CSOP/SOP-LFA {t['csop-lfa'] / t['sop-lfa']:.3f}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print(f"written: {args.out}")


if __name__ == "__main__":
    main()
