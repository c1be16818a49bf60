"""Fluid-solver throughput: one LES step against its FFT floor, and against fluidsim.

    python benchmarks/fluid.py [--sizes 64 128] [--repeats 20] [--threads N] [--no-fluidsim]

For each grid size it prints, measured in the same process:

- the time of one 3-D real FFT (forward and inverse, FFTW, all cores on one
  transform, best of many; the "FFT" of the target);
- the time of one full LES step (the ``hit`` preset: Smagorinsky, triggered
  forcing, RK3) and of one right-hand-side evaluation, median and best;
- the step's FFT floor: the transforms the step executes times the FFT time,
  and the step's cost in units of that floor; and the same ratio with each
  step timed right after its own short FFT probe, which a drift of the
  machine between the two measurements does not move;
- if fluidsim is installed (``pip install stocoll[bench]``), the cost of one
  right-hand-side evaluation of its pseudo-spectral ``ns3d`` solver (DNS, no
  sub-grid model) and of one of our DNS right-hand sides, on the same grid.

Machine details are printed first. Timings on a shared machine are noisy:
compare numbers within one run.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time

import numpy as np

from limits import FFTProbe, triad_bandwidth  # noqa: E402  (same directory)


def machine() -> str:
    import numba
    import pyfftw

    from stocoll.simulation import _cpu_name
    from stocoll.threads import available_cores

    return (f"machine: {_cpu_name()}, {available_cores()} cores, {platform.platform()}\n"
            f"python {sys.version.split()[0]}, numpy {np.__version__}, numba {numba.__version__}, "
            f"pyfftw {pyfftw.__version__}")


def timeit(fn, repeats: int, warmup: int = 2) -> tuple[float, float]:
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), min(ts)


def our_solver(n: int, threads: int, dns: bool):
    from stocoll.config import load_config
    from stocoll.simulation import Simulation

    over = [f"numerics.grid_points={n}", f"numerics.threads={threads}", "numerics.fft_planner=\"measure\"",
            "run.stop_steps=1000000"]
    if dns:
        over += ["sgs.model=\"none\"", "forcing.scheme=\"none\""]
    sim = Simulation(load_config("hit", over), write=False)
    return sim.fluid


def fluidsim_rhs(n: int, repeats: int):
    """Median and best time of one nonlinear-tendency evaluation of fluidsim's ns3d (or None)."""
    try:
        from fluidsim.solvers.ns3d.solver import Simul
    except ImportError:
        return None
    params = Simul.create_default_params()
    params.output.HAS_TO_SAVE = False
    params.output.periods_print.print_stdout = 0
    params.oper.nx = params.oper.ny = params.oper.nz = n
    params.oper.Lx = params.oper.Ly = params.oper.Lz = 2 * np.pi
    params.nu_2 = 1e-3
    params.init_fields.type = "noise"
    params.time_stepping.type_time_scheme = "RK4"
    params.NEW_DIR_RESULTS = True
    params.short_name_type_run = "bench"
    params.output.sub_directory = "stocoll-bench"
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        sim = Simul(params)
    state = sim.state.state_spect
    return timeit(lambda: sim.tendencies_nonlin(state), repeats)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[64, 128])
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--threads", type=int, default=0, help="0: all cores")
    ap.add_argument("--no-fluidsim", action="store_true")
    args = ap.parse_args(argv)
    from stocoll.threads import available_cores

    threads = args.threads or available_cores()
    print(machine())
    print(f"threads: {threads}; triad bandwidth measured in this run {triad_bandwidth() / 1e9:.1f} GB/s\n")
    for n in args.sizes:
        reps = args.repeats if n <= 64 else max(5, args.repeats // 4)
        probe = FFTProbe(n, threads)
        t_fft = probe.time(5 * reps)
        fluid = our_solver(n, threads, dns=False)
        fluid.step()
        b = fluid.backend
        c0 = b.transforms
        fluid.step()
        per_step = b.transforms - c0
        med, best = timeit(fluid.step, reps)
        # each step timed right after the FFT probe: the ratio of the pair is immune to the machine's drift
        ratios = []
        for _ in range(reps):
            t_probe = probe.time(3)
            t0 = time.perf_counter()
            fluid.step()
            ratios.append((time.perf_counter() - t0) / (per_step * t_probe))
        rmed, rbest = timeit(lambda: fluid.rhs(fluid.c, fluid._rates[0]), reps)
        floor = per_step * t_fft
        print(f"{n}^3 LES step (Smagorinsky, triggered forcing, {fluid.tableau.name}):")
        print(f"  one 3-D real FFT ({threads} threads, FFTW)   {t_fft * 1e3:8.3f} ms")
        print(f"  transforms per step                     {per_step:8d}")
        print(f"  FFT floor of a step                     {floor * 1e3:8.2f} ms")
        print(f"  step, median / best                     {med * 1e3:8.2f} / {best * 1e3:.2f} ms"
              f"   = {med / floor:.2f} / {best / floor:.2f} x FFT floor")
        print(f"  step / FFT floor, each step beside its own FFT probe, median / best   "
              f"{statistics.median(ratios):.2f} / {min(ratios):.2f}")
        print(f"  steps per second (median)               {1 / med:8.1f}")
        print(f"  one LES right-hand side, median / best  {rmed * 1e3:8.2f} / {rbest * 1e3:.2f} ms (13 FFTs)")
        b.close()
        dns = our_solver(n, threads, dns=True)
        dmed, dbest = timeit(lambda: dns.rhs(dns.c, dns._rates[0]), reps)
        print(f"  one DNS right-hand side, median / best  {dmed * 1e3:8.2f} / {dbest * 1e3:.2f} ms (8 FFTs)")
        dns.backend.close()
        if not args.no_fluidsim:
            fs = fluidsim_rhs(n, reps)
            if fs is None:
                print("  fluidsim not installed: pip install 'stocoll[bench]' to compare")
            else:
                print(f"  fluidsim ns3d right-hand side, median / best {fs[0] * 1e3:8.2f} / {fs[1] * 1e3:.2f} ms"
                      f"   (ours, DNS: {fs[0] / dmed:.2f} x faster by median)")
        print()


if __name__ == "__main__":
    os.environ.setdefault("FLUIDSIM_PATH", os.path.join(os.environ.get("TMPDIR", "/tmp"), "fluidsim-bench"))
    main()
