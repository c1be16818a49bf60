"""Where CSOP-LFA's fluid step spends its time beyond the collision-free push.

    python benchmarks/lfa_phases.py [--count 625000] [--steps 10] [--positions CHECKPOINT CLOUD]

Case I particles (d_p = 656 um, rho_p = 25 kg/m^3; 625 000 is the paper's
volume fraction 0.044) in the 64^3 field of ``benchmarks/particles.py``, one
fluid step of 10 sub-steps. Timed interleaved, each from the same start, each
round's times over that round's push, the median over the rounds:

- ``push``: the fused collision-free push of the 10 sub-steps;
- ``csop-lfa off``: the model's fluid step with its collisions not yet on
  (``start_step`` ahead): the fused kernel pushes and sums the moments;
- ``csop-lfa global``: collisions on, the global ``n_p`` (no counts);
- ``csop-lfa local``: collisions on, the local ``n_p`` of the 3x3x3 block
  around each particle's cell (the paper's choice at this density);
- ``block counts``: the per-step count of the local ``n_p`` alone.

The differences take the LFA's cost apart: the fused kernel and its moments
(``off - push``), the acceptance draw (a Philox block per particle and
sub-step), its bound and the collisions (``global - off``), and the local
count (``local - global``, of which ``block counts`` once per step).

``--positions CHECKPOINT CLOUD``: the particles' positions and velocities
from a run's ``checkpoint.npz`` (the cloud named ``CLOUD``, its count), so
the local ``n_p`` is that of the run's preferential concentration rather
than of uniform positions; the fluid seen is still the benchmark field's.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from stocoll.particles import kernels as K

from limits import report as limits_report  # noqa: E402  (same directory)
from limits import triad_bandwidth  # noqa: E402
from particles import DT, MU, RHO_F, RHO_P, D, L, case_cloud, field  # noqa: E402  (same directory)

SUBSTEPS = 10


def checkpoint_cloud(u: np.ndarray, checkpoint: str, name: str):
    """The benchmark's case-I cloud with the positions and velocities of the cloud ``name`` of a run's
    ``checkpoint.npz``, sorted by grid cell, the fluid seen interpolated from ``u``."""
    from stocoll.particles import FreeMotion, Mover, ParticleCloud

    with np.load(checkpoint) as z:
        x, v = np.ascontiguousarray(z[f"particles/{name}/x"]), np.ascontiguousarray(z[f"particles/{name}/v"])
    n = u.shape[1]
    c = ParticleCloud(x=x, v=v, uf=np.zeros_like(x), ids=np.arange(x.shape[1], dtype=np.int64), diameter=D,
                      density=RHO_P, name=name, mover=Mover(), collisions=FreeMotion())
    c.set_fluid(RHO_F, MU)
    c.sort_by_cell(n, L)
    K.interpolate(K.point_major(u), K.whole_frame(n), c.x, n / L, K.TRICUBIC, c.uf)
    return c


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=625_000, help="particles (625 000: the paper's case I)")
    ap.add_argument("--steps", type=int, default=10, help="fluid steps timed per variant")
    ap.add_argument("--positions", nargs=2, metavar=("CHECKPOINT", "CLOUD"),
                    help="positions and velocities of the cloud CLOUD of a run's checkpoint.npz")
    args = ap.parse_args(argv)
    import numba

    from stocoll.collisions import COLLISION_MODELS
    from stocoll.kernels import NUMBA
    from stocoll.particles import StepContext
    from stocoll.simulation import _cpu_name

    print(f"machine: {_cpu_name()}, numba {numba.__version__}, {numba.get_num_threads()} threads")
    print(limits_report(triad_bandwidth()))
    u = field(64)
    if args.positions:
        c = checkpoint_cloud(u, *args.positions)
        args.count = c.count
    else:
        c = case_cloud(u, args.count, D)
    start = (c.x.copy(), c.v.copy(), c.uf.copy())
    models = {}
    for name, extra in (("csop-lfa off", dict(number_density="local", start_step=10**9)),
                        ("csop-lfa global", dict(number_density="global")),
                        ("csop-lfa local", dict(number_density="local"))):
        sc = COLLISION_MODELS["csop"](frequency="lfa", r_fp=0.82, lagrangian_time=0.026, seed=3, stream="csop-lfa",
                                      **extra)
        sc.bind(c, L, 64, DT * SUBSTEPS, SUBSTEPS)
        sc.initialize(c, NUMBA)
        models[name] = sc
    frame = K.whole_frame(u.shape[1])
    up = K.point_major(u)

    def reset():
        for a, b in zip((c.x, c.v, c.uf), start):
            a[...] = b

    def push(step):
        K.advance(c.x, c.v, c.uf, up, frame, 64 / L, L, c.inv_tau_stokes, c.re_coef, DT, SUBSTEPS, K.TRICUBIC,
                  K.SCHILLER_NAUMANN, K.VERLET, K.NO_GRAVITY, K.NO_IMPULSE)

    def model(sc):
        def run(step):
            c.collisions = sc
            c.advance(StepContext(u, 64 / L, L, DT, SUBSTEPS, step, step * DT * SUBSTEPS, NUMBA))
        return run

    def counts(step):
        models["csop-lfa local"]._count_blocks(c, NUMBA)

    counts(0)
    blocks = models["csop-lfa local"].counts[0]
    print(f"the fullest 3x3x3 block holds {blocks.max() / blocks.mean():.2f} times the mean")
    work = {"push": push, **{name: model(sc) for name, sc in models.items()}, "block counts": counts}
    for run in work.values():
        reset()
        run(0)  # compile
    times = {name: [] for name in work}
    for step in range(1, args.steps + 1):  # interleaved, so drifts of the machine hit all alike
        for name, run in work.items():
            reset()
            t0 = time.perf_counter()
            run(step)
            times[name].append(time.perf_counter() - t0)
    # each variant against the push of the same round, the median over the rounds: the machine's slow
    # spells last seconds, so the best of each variant alone may come from different spells
    ratio = {name: float(np.median(np.array(t) / np.array(times["push"]))) for name, t in times.items()}
    print(f"{args.count} particles, a fluid step of {SUBSTEPS} sub-steps, {args.steps} rounds: the best time, "
          "and the median over the rounds of the time over the same round's push:")
    for name, t in times.items():
        print(f"  {name:16s} {min(t) * 1e3:8.2f} ms   {ratio[name]:6.3f} x push")
    print("  the LFA's cost over the push, taken apart [x push]:")
    parts = {"fused kernel and moments (off - push)": ratio["csop-lfa off"] - 1.0,
             "acceptance draws, bound, collisions (global - off)": ratio["csop-lfa global"] - ratio["csop-lfa off"],
             "local n_p (local - global)": ratio["csop-lfa local"] - ratio["csop-lfa global"],
             "  of which the block counts": ratio["block counts"]}
    for name, r in parts.items():
        print(f"    {name:52s} {r:+7.3f}")


if __name__ == "__main__":
    main()
