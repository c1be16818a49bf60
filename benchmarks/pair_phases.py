"""What a pass of the pair model costs beyond the push: its lists and its pair pass, each timed alone.

    python benchmarks/pair_phases.py [--count 625000] [--every 5] [--repeats 7]

Case I particles (``benchmarks/particles.py``: sorted by grid cell, moved with the 64^3 field) are pushed
``--every`` sub-steps, as between two passes of ``stochastic.collide_every``; then, each ``--repeats``
times from the same state (restored, untimed, before each), the push of a fluid step of ten sub-steps in
calls of ``--every`` (as the model pushes; the fused collision-free push of the ratios), the
lists afresh (``PairCollisions._lists``: the counting sort and the crowded cells), the pair pass
(``collide_pairs``) with random pairs and with the nearest in turn, and the cloud's moment sums of a fluid
step. Prints the medians (the first call left out) against a sub-step of that push, what the passes and
the moment sums add to a fluid step, and the machine's limits measured in the same run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from stocoll.collisions import COLLISION_MODELS
from stocoll.collisions.pairs import ACCEPTANCES, PAIRINGS
from stocoll.kernels import NUMBA
from stocoll.particles import kernels as K

from limits import report as limits_report  # noqa: E402  (same directory)
from limits import triad_bandwidth  # noqa: E402
from particles import DT, D, L, case_cloud, field  # noqa: E402  (same directory)

SUBSTEPS = 10


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=625_000)
    ap.add_argument("--every", type=int, default=5, help="pushes before the timed pass (collide_every)")
    ap.add_argument("--repeats", type=int, default=7)
    a = ap.parse_args(argv)
    print(limits_report(triad_bandwidth()))
    u = field(64)
    frame = K.whole_frame(64)
    up = K.point_major(u)
    c = case_cloud(u, a.count, D)
    sc = COLLISION_MODELS["pairs"](lagrangian_time=0.026, seed=3, stream="pairs", lists="push", pairing="nearest",
                                   collide_every=a.every, acceptance="linear")
    sc.bind(c, L, 64, DT * SUBSTEPS, SUBSTEPS)
    sc.initialize(c, NUMBA)

    def push(substeps):
        K.advance(c.x, c.v, c.uf, up, frame, 64 / L, L, c.inv_tau_stokes, c.re_coef, DT, substeps, K.TRICUBIC,
                  K.SCHILLER_NAUMANN, K.VERLET, K.NO_GRAVITY, K.NO_IMPULSE)

    push(a.every)
    state = [arr.copy() for arr in (c.x, c.v, c.uf)]

    def restore():
        for arr, saved in zip((c.x, c.v, c.uf), state):
            arr[...] = saved

    def pairs(pairing):
        def run():
            NUMBA.collide_pairs(c.x, c.v, c.uf, c.ids, sc.order, *sc.runs, sc.nruns, sc.kappa, 1.0, sc.key, 1,
                                a.every - 1, PAIRINGS[pairing], ACCEPTANCES["linear"], L, sc.work, sc.pair_records,
                                sc.pair_count, sc.pair_capacity)
        return run

    sc._lists(c.x, c.ids, NUMBA, None, c.count)
    sc._ensure_pair_capacity(0.2)
    def step_push():
        for _ in range(SUBSTEPS // a.every):
            push(a.every)

    phases = {"push of a fluid step": step_push,
              "lists afresh": lambda: sc._lists(c.x, c.ids, NUMBA, None, c.count),
              "pair pass, random pairs": pairs("random"),
              "pair pass, nearest in turn": pairs("nearest"),
              "moment sums": lambda: NUMBA.moment_sums(c.v, c.uf, c.re_coef, c.inv_tau_stokes, c.mover.codes[1],
                                                       c.size_class, sc.sums)}
    times = {name: [] for name in phases}
    for _ in range(a.repeats):  # interleaved, so drifts of the machine hit all alike
        for name, fn in phases.items():
            restore()  # each from the same state, the restoring untimed
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    med = {name: float(np.median(t[1:])) for name, t in times.items()}
    tp = med["push of a fluid step"] / SUBSTEPS  # a sub-step of it
    print(f"{c.count} particles after {a.every} pushes, {sc.nruns} crowded cells, medians of {a.repeats - 1}")
    for name, t in med.items():
        print(f"  {name:28s} {t * 1e3:8.2f} ms = {t / tp:5.2f} push sub-steps")
    passes = SUBSTEPS // a.every
    extra = passes * (med["lists afresh"] + med["pair pass, nearest in turn"]) + med["moment sums"]
    print(f"  a fluid step of {SUBSTEPS} sub-steps, {passes} passes with the nearest in turn and the moment sums: "
          f"{extra / (SUBSTEPS * tp):.3f} of its push beyond it")


if __name__ == "__main__":
    main()
