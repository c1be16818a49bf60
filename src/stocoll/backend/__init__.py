"""Transforms and global reductions: the only place the fluid talks to FFT libraries.

An MPI backend (slab or pencil decomposition) replaces :class:`SerialBackend`
by implementing the same methods on local blocks; the physics never calls an
FFT library or ``numpy.sum`` over a whole field directly.
"""

from .fft import FFT_LIBRARIES, SerialBackend, make_backend

__all__ = ["FFT_LIBRARIES", "SerialBackend", "make_backend"]
