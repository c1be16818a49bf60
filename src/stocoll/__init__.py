"""stocoll: Euler–Lagrange LES of particle-laden turbulence with collisions."""

from . import threads as _threads  # noqa: F401  (thread-pool settings before Numba starts)

__version__ = "0.1.0"
