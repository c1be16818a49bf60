"""The slab transform against mpi4py-fft's slab PFFT on the same blocks, and where its time goes.

    mpiexec -n 2 python benchmarks/slab_transform.py [--sizes 64 128] [--repeats 30]

Prints, per size: the largest relative difference of the two results, the time of one forward and one
inverse transform with each (after 3 warm-up calls; ranks synchronised; SIMD-aligned arrays, as the
backend allocates them), and the phases of the forward transform (``rfft2`` of the planes, pack,
all-to-all, 1-D FFTs along axis 0) and of the inverse (1-D FFTs, all-to-all, unpack, ``irfft2``), and
the time of one whole-field 3-D transform on one rank (pyFFTW, one thread, the same planner) measured in
the same run. One process without ``mpiexec`` gives the one-rank baseline of both.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pyfftw
from mpi4py import MPI
from mpi4py_fft import PFFT

from stocoll.backend.slab import SlabTransform


def timed(comm, fn, repeats: int) -> float:
    """Milliseconds per call of ``fn`` on every rank (the slowest)."""
    for _ in range(3):
        fn()
    comm.Barrier()
    t = time.perf_counter()
    for _ in range(repeats):
        fn()
    comm.Barrier()
    return (time.perf_counter() - t) / repeats * 1e3


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[64, 128])
    ap.add_argument("--repeats", type=int, default=30)
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    p = comm.Get_size()
    if comm.rank == 0:
        print(f"slab transforms on {p} rank(s), one thread each (ms per transform)")
        print(f"{'N':>5s} {'rel diff':>9s} {'fwd PFFT':>9s} {'fwd ours':>9s} {'inv PFFT':>9s} {'inv ours':>9s}"
              f" {'whole 1 rank':>12s}   ours forward: rfft2 / pack / all-to-all / fft axis 0;"
              f"   inverse: fft axis 0 / all-to-all / unpack / irfft2")
    for n in args.sizes:
        ref = PFFT(comm, (n, n, n), axes=(0, 1, 2), dtype=np.float64, grid=(p,), backend="fftw",
                   planner_effort="FFTW_ESTIMATE")
        slab = SlabTransform(comm, n)
        u = pyfftw.empty_aligned(slab.physical_shape)
        u[...] = np.random.default_rng(comm.rank).random(slab.physical_shape)
        c1, c2 = (pyfftw.zeros_aligned(slab.spectral_shape, dtype=complex) for _ in range(2))
        r1, r2 = (pyfftw.zeros_aligned(slab.physical_shape) for _ in range(2))
        ref.forward(u, c1, normalize=False)
        slab.forward(u, c2)
        ref.backward(c1.copy(), r1, normalize=False)
        slab.backward(c1.copy(), r2)
        diff = comm.allreduce(max(np.abs(c1 - c2).max() / np.abs(c1).max(),
                                  np.abs(r1 - r2).max() / np.abs(r1).max()), op=MPI.MAX)
        rep = args.repeats
        f_ref = timed(comm, lambda: ref.forward(u, c1, normalize=False), rep)
        f_our = timed(comm, lambda: slab.forward(u, c2), rep)
        b_ref = timed(comm, lambda: ref.backward(c1, r1, normalize=False), rep)
        b_our = timed(comm, lambda: slab.backward(c2, r2), rep)
        # the phases of the forward transform
        slab._r2c.update_arrays(u, slab._t)
        t_fft2 = timed(comm, slab._r2c.execute, rep)
        t, pack = slab._t, slab._pack

        def pack_planes():
            for (cq, dq), off, cnt in zip(slab.rows, slab._send_offsets, slab._send_counts):
                pack[off:off + cnt].reshape(t.shape[0], dq - cq, slab.m)[...] = t[:, cq:dq, :]

        t_pack = timed(comm, pack_planes, rep)
        flat = c2.reshape(-1)
        t_a2a = timed(comm, lambda: comm.Alltoallv([pack, (slab._send_counts, slab._send_offsets), slab._type],
                                                   [flat, (slab._recv_counts, slab._recv_offsets), slab._type]),
                      rep)
        slab._fwd0.update_arrays(c2, c2)
        t_fft1 = timed(comm, slab._fwd0.execute, rep)
        # the phases of the inverse
        w = slab._w
        slab._bwd0.update_arrays(c2, w)
        i_fft1 = timed(comm, slab._bwd0.execute, rep)
        i_a2a = timed(comm, lambda: comm.Alltoallv([w.reshape(-1), (slab._recv_counts, slab._recv_offsets),
                                                    slab._type], [pack, (slab._send_counts, slab._send_offsets),
                                                                  slab._type]), rep)

        def unpack_planes():
            for (cq, dq), off, cnt in zip(slab.rows, slab._send_offsets, slab._send_counts):
                t[:, cq:dq, :] = pack[off:off + cnt].reshape(t.shape[0], dq - cq, slab.m)

        i_unpack = timed(comm, unpack_planes, rep)
        slab._c2r.update_arrays(t, r2)
        i_fft2 = timed(comm, slab._c2r.execute, rep)
        whole = 0.0
        if comm.rank == 0:  # the other ranks wait (busy) at the barrier meanwhile
            uw = pyfftw.empty_aligned((n, n, n))
            cw = pyfftw.empty_aligned((n, n, n // 2 + 1), dtype=complex)
            plan = pyfftw.FFTW(uw, cw, axes=(0, 1, 2), flags=("FFTW_ESTIMATE",), threads=1)
            uw[...] = 1.0
            whole = timed(MPI.COMM_SELF, plan.execute, rep)
        comm.Barrier()
        if comm.rank == 0:
            print(f"{n:5d} {diff:9.1e} {f_ref:9.2f} {f_our:9.2f} {b_ref:9.2f} {b_our:9.2f} {whole:12.2f}   "
                  f"{t_fft2:.3f} / {t_pack:.3f} / {t_a2a:.3f} / {t_fft1:.3f};   "
                  f"{i_fft1:.3f} / {i_a2a:.3f} / {i_unpack:.3f} / {i_fft2:.3f}")


if __name__ == "__main__":
    main()
