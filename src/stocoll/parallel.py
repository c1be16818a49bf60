"""Ranks and their communicator: one object for a serial run and an MPI run alike.

:func:`world` gives :class:`SerialComm` (one rank, every collective the
identity) unless the process was started by ``mpiexec`` with more than one
rank, in which case it gives :class:`MPIComm` around ``mpi4py``'s
``COMM_WORLD``. Everything above this module speaks to the communicator only:
the physics and the output never import ``mpi4py``.

Reductions are the one place results can depend on the rank count: a sum of
per-rank partial sums rounds differently from one sum. Everything that decides
what happens to a particle (positions, random draws, collision tests) is
computed per particle, so only statistics and the fluid's round-off differ.
"""

from __future__ import annotations

import os
import time

import numpy as np

__all__ = ["SerialComm", "MPIComm", "MPIUnavailable", "CommClock", "world"]

#: environment variables set by the MPI launchers (MPICH/Hydra, Open MPI, Slurm's PMI)
LAUNCHER_VARIABLES = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS")
INSTALL_HINT = ('install the MPI extra: apt-get install -y libfftw3-dev && pip install -e ".[mpi]" '
                "(mpi4py, mpich and mpi4py-fft)")


class MPIUnavailable(RuntimeError):
    """Started under ``mpiexec`` without the MPI extra installed."""


def launched_size() -> int:
    """Number of ranks the launcher says it started (1 when not started by a launcher)."""
    for name in ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE"):
        v = os.environ.get(name)
        if v and v.isdigit():
            return int(v)
    return 1


class CommClock:
    """Wall seconds, calls and bytes sent in communication, summed over the calls made under it.

    ``with clock(nbytes):`` around one call adds its wall time (waiting for the
    other ranks included: a collective ends when the slowest rank arrives) and
    ``nbytes`` (what this rank sends; pickled objects count their arrays'
    bytes). Measurement only: nothing reads it but the benchmarks.
    """

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        """Zero the totals."""
        self.seconds, self.calls, self.bytes = 0.0, 0, 0
        self._pending, self._start = 0, 0.0

    def __call__(self, nbytes: int = 0) -> "CommClock":
        self._pending = int(nbytes)
        return self

    def __enter__(self) -> "CommClock":
        self._start = time.perf_counter()
        return self

    def __exit__(self, *exc) -> None:
        self.seconds += time.perf_counter() - self._start
        self.calls += 1
        self.bytes += self._pending
        self._pending = 0

    def __repr__(self) -> str:
        return f"CommClock(seconds={self.seconds:.4g}, calls={self.calls}, bytes={self.bytes})"


def payload_bytes(obj) -> int:
    """Bytes of the NumPy arrays in ``obj`` (an array, or dicts, lists and tuples of them; other leaves 0)."""
    if isinstance(obj, np.ndarray):
        return obj.nbytes
    if isinstance(obj, dict):
        return sum(payload_bytes(v) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return sum(payload_bytes(v) for v in obj)
    return 0


class SerialComm:
    """The communicator of a run on one rank: every collective is the identity."""

    rank = 0
    size = 1
    is_root = True
    comm = None

    def __init__(self):
        #: time in communication (always zero here)
        self.clock = CommClock()

    def allreduce_sum(self, x):
        """``x`` itself (one rank)."""
        return x

    def allreduce_max(self, x):
        """``x`` itself (one rank)."""
        return x

    def allreduce_min(self, x):
        """``x`` itself (one rank)."""
        return x

    def bcast(self, x, root: int = 0):
        """``x`` itself (one rank)."""
        return x

    def allgather(self, x) -> list:
        """``[x]``: the list of every rank's ``x``, on one rank."""
        return [x]

    def gather(self, x, root: int = 0) -> list | None:
        """``[x]``: the list of every rank's ``x``, on one rank."""
        return [x]

    def alltoall(self, items: list) -> list:
        """``items[r]`` goes to rank ``r``: here a copy of ``items`` (the one rank's own items)."""
        return list(items)

    def barrier(self) -> None:
        """Nothing to wait for (one rank)."""

    def any(self, flag: bool) -> bool:
        """``flag`` as a bool (one rank)."""
        return bool(flag)

    def __repr__(self) -> str:
        return "SerialComm()"


class MPIComm:
    """``mpi4py`` communicator behind the same methods as :class:`SerialComm`.

    Array reductions use the buffer interface (no pickling); the rest pickles
    small Python objects.
    """

    def __init__(self, comm):
        from mpi4py import MPI

        self._MPI = MPI
        self.comm = comm
        self.rank = comm.Get_rank()
        self.size = comm.Get_size()
        self.is_root = self.rank == 0
        #: wall time, calls and bytes of every communication through this object (and of the transforms' and
        #: ghost layers' buffer exchanges, which time themselves on it)
        self.clock = CommClock()

    def _reduce(self, x, op):
        if isinstance(x, np.ndarray):
            out = np.empty_like(x)
            with self.clock(x.nbytes):
                self.comm.Allreduce(np.ascontiguousarray(x), out, op=op)
            return out
        with self.clock(8):
            return self.comm.allreduce(x, op=op)

    def allreduce_sum(self, x):
        """Sum of ``x`` over all ranks, on every rank (element-wise for arrays)."""
        return self._reduce(x, self._MPI.SUM)

    def allreduce_max(self, x):
        """Maximum of ``x`` over all ranks, on every rank (element-wise for arrays)."""
        return self._reduce(x, self._MPI.MAX)

    def allreduce_min(self, x):
        """Minimum of ``x`` over all ranks, on every rank (element-wise for arrays)."""
        return self._reduce(x, self._MPI.MIN)

    def bcast(self, x, root: int = 0):
        """Rank ``root``'s ``x``, on every rank."""
        with self.clock(payload_bytes(x) if self.rank == root else 0):
            return self.comm.bcast(x, root=root)

    def allgather(self, x) -> list:
        """The list of every rank's ``x``, by rank, on every rank."""
        with self.clock(payload_bytes(x)):
            return self.comm.allgather(x)

    def gather(self, x, root: int = 0) -> list | None:
        """The list of every rank's ``x``, by rank, on rank ``root`` (``None`` elsewhere)."""
        with self.clock(payload_bytes(x)):
            return self.comm.gather(x, root=root)

    def alltoall(self, items: list) -> list:
        """``items[r]`` goes to rank ``r``; returns what each rank sent here, by sender."""
        with self.clock(payload_bytes(items)):
            return self.comm.alltoall(items)

    def barrier(self) -> None:
        """Wait until every rank gets here."""
        with self.clock():
            self.comm.Barrier()

    def any(self, flag: bool) -> bool:
        """Whether ``flag`` is true on at least one rank, on every rank."""
        with self.clock(1):
            return bool(self.comm.allreduce(bool(flag), op=self._MPI.LOR))

    def __repr__(self) -> str:
        return f"MPIComm(rank={self.rank}, size={self.size})"


_WORLD = None


def world():
    """The communicator of this process: :class:`MPIComm` under ``mpiexec -n N`` (N > 1), else :class:`SerialComm`.

    Raises :class:`MPIUnavailable` when a launcher started several ranks but
    ``mpi4py`` is not installed (each rank would otherwise run the whole case
    on its own and write the same files).
    """
    global _WORLD
    if _WORLD is not None:
        return _WORLD
    size = launched_size()
    if size <= 1:
        _WORLD = SerialComm()
        return _WORLD
    try:
        from mpi4py import MPI
    except ImportError:
        raise MPIUnavailable(f"started by mpiexec with {size} ranks, but mpi4py is not installed: {INSTALL_HINT}") \
            from None
    _WORLD = MPIComm(MPI.COMM_WORLD) if MPI.COMM_WORLD.Get_size() > 1 else SerialComm()
    return _WORLD
