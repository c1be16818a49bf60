"""Cost of the pair model's cell lists after every push: made from scratch or from those of the push before.

    python benchmarks/pair_lists.py [--count 625000] [--substeps 40] [--every 1]

Case I particles (``benchmarks/particles.py``: sorted by grid cell once, then moving with the 64^3 field,
so that they drift from that order as between the simulation's sorts) are pushed one sub-step at a time;
after each push the lists of the grid cells (``subcells = 1``) or of their 2^3 subcells (``subcells = 2``)
are made either afresh (``cell_lists`` and the crowded cells) or from the last ones (``resort_by_cell``);
with ``--every k`` after every ``k``-th push only (``stochastic.collide_every``: the particles move ``k``
sub-steps between two lists).
Prints each per sub-step, against the push of the same sub-step, with the machine's limits measured in the
same run. The first quarter of the sub-steps is left out (compilation, first lists).
"""

from __future__ import annotations

import argparse
import time

from stocoll.collisions import COLLISION_MODELS
from stocoll.kernels import NUMBA
from stocoll.particles import kernels as K

from limits import report as limits_report  # noqa: E402  (same directory)
from limits import triad_bandwidth  # noqa: E402
from particles import DT, D, L, case_cloud, field  # noqa: E402  (same directory)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=625_000)
    ap.add_argument("--substeps", type=int, default=40, help="lists made (each after --every pushes)")
    ap.add_argument("--every", type=int, default=1, help="pushes between two lists")
    a = ap.parse_args(argv)
    print(limits_report(triad_bandwidth()))
    u = field(64)
    frame = K.whole_frame(64)
    up = K.point_major(u)
    skip = a.substeps // 4
    for subcells in (1, 2):
        for way in ("from scratch", "from the last lists"):
            c = case_cloud(u, a.count, D)
            sc = COLLISION_MODELS["pairs"](lagrangian_time=0.026, seed=3, subcells=subcells, lists="push",
                                           stream="pairs")
            sc.bind(c, L, 64, DT * 10, 10)
            sc.initialize(c, NUMBA)
            t_push = t_lists = 0.0
            for s in range(a.substeps):
                t0 = time.perf_counter()
                K.advance(c.x, c.v, c.uf, up, frame, 64 / L, L, c.inv_tau_stokes, c.re_coef, DT, a.every, K.TRICUBIC,
                          K.SCHILLER_NAUMANN, K.VERLET, K.NO_GRAVITY, K.NO_IMPULSE)
                t1 = time.perf_counter()
                if way == "from scratch":
                    sc._lists(c.x, c.ids, NUMBA, None, c.count)
                else:
                    sc._resorted(c, NUMBA)
                t2 = time.perf_counter()
                if s >= skip:
                    t_push += t1 - t0
                    t_lists += t2 - t1
            n = a.substeps - skip
            push = t_push / (n * a.every)  # one push sub-step
            print(f"{c.count} particles, subcells {subcells}, lists {way:20s}: {t_lists / n * 1e3:7.2f} ms per "
                  f"lists = {t_lists / n / push:5.2f} x a push sub-step ({push * 1e3:.1f} ms), "
                  f"{sc.nruns} crowded cells, after every {a.every} pushes")


if __name__ == "__main__":
    main()
