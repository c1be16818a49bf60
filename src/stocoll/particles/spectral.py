"""Exact evaluation of a spectral velocity field at arbitrary points (for tests and error measurement).

``u(x) = sum_k c(k) exp(i k.x)`` summed over every retained mode: O(modes x points),
so only for a few thousand points. The interpolation components are measured
against it.
"""

from __future__ import annotations

import numpy as np

from ..grid import SpectralGrid


def spectral_velocity(grid: SpectralGrid, c: np.ndarray, x: np.ndarray, chunk: int = 256) -> np.ndarray:
    """Velocity (3, m) at points ``x`` (3, m) [m] from coefficients ``c`` (3, N, N, N//2+1)."""
    mask = grid.dealias_mask > 0
    kx, ky, kz = grid.wavevector
    KX, KY, KZ = np.meshgrid(kx, ky, kz, indexing="ij")
    k = np.stack([KX[mask], KY[mask], KZ[mask]])  # (3, M)
    w = np.broadcast_to(grid.weight, mask.shape)[mask]  # conjugate partners of the half layout
    cm = c[:, mask] * w  # (3, M)
    out = np.empty((3, x.shape[1]))
    for s in range(0, x.shape[1], chunk):
        phase = np.exp(1j * (x[:, s:s + chunk].T @ k))  # (m, M)
        out[:, s:s + chunk] = (phase @ cm.T).real.T
    return out
