"""Periodic box and its Fourier grid.

The fluid lives in a triply periodic cube of side ``L`` [m] sampled on
``N^3`` points ``x_j = j L / N``. Fields are stored in spectral space as
Fourier coefficients ``c(k)`` of the real-to-complex ("half") layout, shape
``(N, N, N//2 + 1)``, normalised so that

    u(x) = sum_k c(k) exp(i k . x),        k = (2 pi / L) (n_x, n_y, n_z).

With this normalisation Parseval reads ``<u^2> = sum_full |c|^2``; in the half
layout every mode with ``0 < n_z < N/2`` stands for itself and its conjugate,
hence :attr:`SpectralGrid.weight` (1 on the ``n_z = 0`` and ``n_z = N/2``
planes, 2 elsewhere).

Dealiasing is Orszag's 2/3 rule with a cubic mask: modes with
``|n_i| < N/3`` in every direction are kept, all others are zero. Products of
two retained fields are then exact on the retained modes, which makes the
discrete nonlinear term conserve energy to round-off.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

__all__ = ["PeriodicBox", "SpectralGrid"]


@dataclass(frozen=True)
class PeriodicBox:
    """A periodic cube.

    Parameters
    ----------
    length : float
        Side ``L`` of the cube [m], > 0.
    points : int
        Grid points per direction ``N`` (even, >= 8).
    """

    length: float
    points: int

    def __post_init__(self):
        if not (self.length > 0 and np.isfinite(self.length)):
            raise ValueError(f"box length = {self.length!r}: must be a finite number > 0 [m]")
        if self.points < 8 or self.points % 2:
            raise ValueError(f"grid points = {self.points!r}: must be an even integer >= 8")

    @property
    def spacing(self) -> float:
        """Grid spacing ``dx = L / N`` [m]; also the LES filter width."""
        return self.length / self.points

    @property
    def volume(self) -> float:
        """Box volume ``L^3`` [m^3]."""
        return self.length**3

    @property
    def kappa0(self) -> float:
        """Fundamental wavenumber ``2 pi / L`` [1/m]."""
        return 2.0 * np.pi / self.length


@dataclass(frozen=True, eq=False)
class SpectralGrid:
    """Wavenumbers, masks and weights of the half (rfft) layout of a box.

    All arrays broadcast to the spectral shape ``(N, N, N//2 + 1)``, or, on a
    grid made by :meth:`local` (one rank's block of a distributed field), to
    :attr:`local_spectral_shape`: every wavenumber array then holds the
    block's modes only, and the whole-grid operations (:meth:`enforce_hermitian`)
    are the backend's.

    Parameters
    ----------
    box : PeriodicBox
    spectral_block, physical_block : tuple of three ``(start, stop)`` or None
        The global index ranges of this rank's spectral and physical arrays;
        ``None`` for the whole grid.
    """

    box: PeriodicBox
    spectral_block: tuple[tuple[int, int], ...] | None = None
    physical_block: tuple[tuple[int, int], ...] | None = None

    def local(self, spectral_block, physical_block) -> "SpectralGrid":
        """The same grid restricted to one rank's blocks (global index ranges per axis)."""
        return replace(self, spectral_block=tuple(tuple(map(int, b)) for b in spectral_block),
                       physical_block=tuple(tuple(map(int, b)) for b in physical_block))

    @property
    def whole(self) -> "SpectralGrid":
        """The grid of the whole box (``self`` when it is not a block)."""
        return self if self.spectral_block is None else SpectralGrid(self.box)

    @property
    def is_block(self) -> bool:
        """Whether this grid is one rank's block of a distributed field (made by :meth:`local`)."""
        return self.spectral_block is not None

    @property
    def spectral_slices(self) -> tuple[slice, slice, slice]:
        """This grid's part of the global spectral array."""
        if self.spectral_block is None:
            return (slice(None),) * 3
        return tuple(slice(a, b) for a, b in self.spectral_block)

    @property
    def physical_slices(self) -> tuple[slice, slice, slice]:
        """This grid's part of the global physical array."""
        if self.physical_block is None:
            return (slice(None),) * 3
        return tuple(slice(a, b) for a, b in self.physical_block)

    @property
    def local_spectral_shape(self) -> tuple[int, int, int]:
        """Shape of this grid's spectral arrays (the block's, or ``(N, N, N//2+1)`` for the whole grid)."""
        if self.spectral_block is None:
            return self.spectral_shape
        return tuple(b - a for a, b in self.spectral_block)

    @property
    def local_physical_shape(self) -> tuple[int, int, int]:
        """Shape of this grid's physical arrays (the block's, or ``(N, N, N)`` for the whole grid)."""
        if self.physical_block is None:
            return self.physical_shape
        return tuple(b - a for a, b in self.physical_block)

    @property
    def n(self) -> int:
        """Grid points per side ``N``."""
        return self.box.points

    @property
    def physical_shape(self) -> tuple[int, int, int]:
        """Shape ``(N, N, N)`` of a whole physical field."""
        return (self.n, self.n, self.n)

    @property
    def spectral_shape(self) -> tuple[int, int, int]:
        """Shape ``(N, N, N//2+1)`` of a whole spectral field (half layout)."""
        return (self.n, self.n, self.n // 2 + 1)

    @cached_property
    def integer_wavenumbers(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Integer wavenumbers ``(n_x, n_y, n_z)`` as broadcastable 3-D arrays."""
        n = self.n
        nx = np.fft.fftfreq(n, 1.0 / n).astype(np.int64)
        nz = np.arange(n // 2 + 1, dtype=np.int64)
        s0, s1, s2 = self.spectral_slices
        return nx[s0, None, None], nx[None, s1, None], nz[None, None, s2]

    @cached_property
    def wavevector(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Wavenumbers ``(k_x, k_y, k_z)`` [1/m], 1-D arrays of lengths N, N, N//2+1.

        The Nyquist wavenumber ``n = -N/2`` is kept as it is: it is removed by the
        dealiasing mask before it can matter.
        """
        ix, iy, iz = self.integer_wavenumbers
        k0 = self.box.kappa0
        return (k0 * ix.ravel().astype(float), k0 * iy.ravel().astype(float), k0 * iz.ravel().astype(float))

    @cached_property
    def k2(self) -> np.ndarray:
        """``|k|^2`` [1/m^2], spectral shape."""
        kx, ky, kz = self.wavevector
        return kx[:, None, None] ** 2 + ky[None, :, None] ** 2 + kz[None, None, :] ** 2

    @cached_property
    def kmag(self) -> np.ndarray:
        """``|k|`` [1/m], spectral shape."""
        return np.sqrt(self.k2)

    @cached_property
    def inverse_k2(self) -> np.ndarray:
        """``1 / |k|^2`` with 0 at ``k = 0`` (the mean mode is never projected)."""
        k2 = self.k2
        out = np.zeros_like(k2)
        np.divide(1.0, k2, out=out, where=k2 > 0)
        return out

    @cached_property
    def dealias_cutoff(self) -> int:
        """Largest retained integer wavenumber per direction, ``ceil(N/3) - 1``."""
        return -(-self.n // 3) - 1

    @cached_property
    def dealias_mask(self) -> np.ndarray:
        """2/3-rule mask (float 0/1), spectral shape."""
        ix, iy, iz = self.integer_wavenumbers
        m = self.dealias_cutoff
        keep = (np.abs(ix) <= m) & (np.abs(iy) <= m) & (np.abs(iz) <= m)
        return keep.astype(np.float64)

    @cached_property
    def kmax_dealiased(self) -> float:
        """Largest retained wavenumber per direction [1/m]."""
        return self.dealias_cutoff * self.box.kappa0

    @cached_property
    def weight(self) -> np.ndarray:
        """Parseval weight of the half layout (1 or 2), shape ``(1, 1, N//2+1)``."""
        w = np.full(self.n // 2 + 1, 2.0)
        w[0] = 1.0
        w[-1] = 1.0  # n_z = N/2 (Nyquist) plane: its own conjugate
        return w[None, None, self.spectral_slices[2]]

    @cached_property
    def shell_index(self) -> np.ndarray:
        """Spectral shell of each mode, ``round(|k| / kappa0)`` (int), spectral shape."""
        return np.rint(self.kmag / self.box.kappa0).astype(np.int64)

    @cached_property
    def shell_count(self) -> int:
        """Number of shells reported in spectra: 0 .. ``sqrt(3) * cutoff``."""
        return int(np.ceil(np.sqrt(3.0) * self.dealias_cutoff)) + 1

    @cached_property
    def shell_wavenumbers(self) -> np.ndarray:
        """Centre wavenumber of each spectral shell [1/m], shape ``(shell_count,)``."""
        return self.box.kappa0 * np.arange(self.shell_count, dtype=float)

    @cached_property
    def hermitian_mirror(self) -> tuple[np.ndarray, np.ndarray]:
        """Indices ``(i', j')`` of ``(-n_x, -n_y)`` on the ``n_z = 0`` plane."""
        idx = (-np.arange(self.n)) % self.n
        return idx[:, None], idx[None, :]

    def physical_coordinates(self) -> np.ndarray:
        """Grid-point coordinates ``x_j = j L / N`` [m], shape ``(N,)``."""
        return np.arange(self.n) * self.box.spacing

    def physical_axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """This grid's grid-point coordinates along each axis [m] (the block's part of :meth:`physical_coordinates`)."""
        x = self.physical_coordinates()
        return tuple(x[s] for s in self.physical_slices)

    def shell_spectrum(self, density: np.ndarray) -> np.ndarray:
        """Sum a spectral-shape energy density over shells.

        ``density`` must already include the half-layout weight. Returns shape
        ``(shell_count,)``; modes beyond the last shell are dropped (they are
        outside the dealiasing mask anyway).
        """
        idx = self.shell_index.ravel()
        out = np.bincount(idx, weights=density.ravel(), minlength=self.shell_count)
        return out[: self.shell_count]

    def project(self, c: np.ndarray) -> None:
        """In place: ``c <- (I - k k^T / k^2) c``, the divergence-free part; (3, N, N, Nh)."""
        kx, ky, kz = self.wavevector
        kx, ky, kz = kx[:, None, None], ky[None, :, None], kz[None, None, :]
        kc = (kx * c[0] + ky * c[1] + kz * c[2]) * self.inverse_k2
        c[0] -= kx * kc
        c[1] -= ky * kc
        c[2] -= kz * kc

    def enforce_hermitian(self, field_hat: np.ndarray) -> None:
        """Make the ``n_z = 0`` (and Nyquist) plane of a half-layout field Hermitian, in place.

        ``field_hat`` has shape ``(..., N, N, N//2+1)``. The plane is replaced by
        ``(c + conj(c_mirror)) / 2``, which is what a real field would hold.
        """
        if self.is_block:
            raise ValueError("enforce_hermitian needs the whole grid: on a block, use the backend's")
        mi, mj = self.hermitian_mirror
        for plane in (0, self.n // 2):
            p = field_hat[..., plane]
            p[...] = 0.5 * (p + np.conj(p[..., mi, mj]))
