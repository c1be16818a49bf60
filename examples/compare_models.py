"""
Collision models compared on one flow
=====================================

The same particles with DPS, SOP and CSOP, built as Python objects.

Run it::

    python examples/compare_models.py [--count 50000] [--stop-time 0.3]

One-way coupling lets any number of clouds share one turbulent flow, so each
model sees the same fluid: the differences in the table are the models'.
The clouds are components passed to ``Simulation`` directly (the TOML
``[[particles]]`` tables are the same arguments on disk).
"""

from __future__ import annotations

import argparse

from stocoll.collisions import CSOP, SOP, DeterministicCollisions
from stocoll.config import load_config
from stocoll.particles import Mover, make_cloud
from stocoll.simulation import Simulation

L, D, RHO_P, RHO_F, MU = 0.128, 6.56e-4, 25.0, 1.17, 1.72e-5


def cloud(name: str, model, count: int):
    c = make_cloud(count, L, D, RHO_P, seed=7, name=name, mover=Mover("schiller_naumann", "tricubic", "verlet"),
                   collisions=model)
    c.set_fluid(RHO_F, MU)
    return c


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=50_000)
    ap.add_argument("--stop-time", type=float, default=0.3)
    ap.add_argument("--grid", type=int, default=64)
    args = ap.parse_args(argv)
    hold = dict(start_step=100, covariance="project")  # the paper waits 100 steps before stochastic collisions
    clouds = [cloud("dps", DeterministicCollisions(), args.count),
              cloud("sop-gfa", SOP(frequency="gfa", seed=7, stream="sop-gfa", **hold), args.count),
              cloud("csop-gfa", CSOP(frequency="gfa", seed=7, stream="csop-gfa", **hold), args.count)]
    start = min(0.15, args.stop_time / 2)  # averages after the particles forget their initial velocity
    config = load_config("hit", [f"run.stop_time={args.stop_time}", f"numerics.grid_points={args.grid}",
                                 f"output.averages_start_time={start}", f"output.pdf_start_time={start}"])
    sim = Simulation(config, write=False, clouds=clouds)
    summary = sim.run(progress=False)
    print(f"{'cloud':10s} {'q_p^2':>9s} {'R_fp':>7s} {'f_c [1/s]':>10s} {'R_pp coll':>10s}")
    def show(value, width, digits):
        return f"{value:{width}.{digits}f}" if value is not None else f"{'n/a':>{width}s}"

    for name, a in summary["particles"].items():
        print(f"{name:10s} {show(a['q_p2'], 9, 4)} {show(a['r_fp'], 7, 3)} {show(a['collision_frequency'], 10, 2)} "
              f"{show(a['r_pp'], 10, 3)}")
    return summary


if __name__ == "__main__":
    main()
