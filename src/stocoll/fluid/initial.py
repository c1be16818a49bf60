"""Initial velocity fields, chosen by name (:data:`INITIAL_CONDITIONS`).

Each returns Fourier coefficients ``(3, N, N, N//2+1)`` [m/s] in the
convention of :mod:`stocoll.grid`; the solver projects and dealiases them.
"""

from __future__ import annotations

import numpy as np

from ..grid import SpectralGrid
from ..registry import Registry
from ..rng import philox

#: initial fields: name -> function ``(grid, initial_config, backend) -> Fourier coefficients``
INITIAL_CONDITIONS = Registry("initial field", "initial.kind")


def random_isotropic(grid: SpectralGrid, energy: float, peak_wavenumber: float, seed: int,
                     backend=None) -> np.ndarray:
    """Random-phase isotropic field with ``E(k) ∝ k^4 exp(-2 (k/k_p)^2)``, kinetic energy ``energy``.

    ``energy`` [m^2/s^2] is ``1/2 <u.u>`` after projection and dealiasing;
    ``peak_wavenumber`` ``k_p`` [1/m] is where the model spectrum peaks. The
    random numbers are drawn in the global order of the modes whatever the
    grid's block (:func:`_block_normals`), so every rank count gives the same field.
    """
    rng = philox(seed)
    shape = (3,) + grid.whole.spectral_shape
    c = _block_normals(rng, shape, grid.spectral_slices)
    c = c + 1j * _block_normals(rng, shape, grid.spectral_slices)
    k = grid.kmag
    spectrum = k**4 * np.exp(-2.0 * (k / peak_wavenumber) ** 2)
    amp = np.zeros_like(k)
    np.divide(np.sqrt(spectrum), k, out=amp, where=k > 0)  # per-mode amplitude ∝ sqrt(E / k^2)
    c *= amp * grid.dealias_mask
    grid.project(c)
    if backend is None:
        grid.enforce_hermitian(c)
        e = 0.5 * np.sum(grid.weight * np.abs(c) ** 2)
    else:
        backend.enforce_hermitian(c)
        e = 0.5 * backend.global_sum(grid.weight * np.abs(c) ** 2)
    if e > 0:
        c *= np.sqrt(energy / e)
    return c


def _block_normals(rng: np.random.Generator, shape: tuple[int, ...], block: tuple[slice, slice, slice]) -> np.ndarray:
    """The block ``[:, *block]`` of ``rng.standard_normal(shape)``, drawn plane by plane (memory of one plane).

    A generator's stream does not depend on how it is cut into draws, so every
    block is the same numbers as the corresponding part of one whole draw.
    """
    if all(s == slice(None) for s in block):
        return rng.standard_normal(shape)
    lead, n0 = shape[0], shape[1]
    plane = shape[2:]
    rows = range(n0)[block[0]]
    out = np.empty((lead, len(rows)) + tuple(len(range(m)[s]) for m, s in zip(plane, block[1:])))
    for comp in range(lead):
        for i in range(n0):
            p = rng.standard_normal(plane)
            if i in rows:
                out[comp, i - rows.start] = p[block[1], block[2]]
    return out


def taylor_green(grid: SpectralGrid, velocity: float, backend) -> np.ndarray:
    """3-D Taylor–Green vortex: ``u = V0 sin(k0 x) cos(k0 y) cos(k0 z)``, ``v = -V0 cos sin cos``, ``w = 0``.

    ``k0 = 2 pi / L``; for ``L = 2 pi`` this is the classic case (Brachet et al. 1983).
    """
    X, Y, Z = np.meshgrid(*(x * grid.box.kappa0 for x in grid.physical_axes()), indexing="ij")
    u = np.stack([velocity * np.sin(X) * np.cos(Y) * np.cos(Z),
                  -velocity * np.cos(X) * np.sin(Y) * np.cos(Z), np.zeros_like(X)])
    return _to_spectral(grid, u, backend)


def taylor_green_2d(grid: SpectralGrid, velocity: float, backend, mode: int = 1) -> np.ndarray:
    """2-D Taylor–Green mode ``u = V0 sin(m k0 x) cos(m k0 y)``, ``v = -V0 cos sin``, ``w = 0``.

    An exact Navier–Stokes solution: the nonlinear term is a pure gradient, and the
    field decays as ``exp(-2 nu (m k0)^2 t)``.
    """
    X, Y, _ = np.meshgrid(*(x * grid.box.kappa0 * mode for x in grid.physical_axes()), indexing="ij")
    u = np.stack([velocity * np.sin(X) * np.cos(Y), -velocity * np.cos(X) * np.sin(Y), np.zeros_like(X)])
    return _to_spectral(grid, u, backend)


def rest(grid: SpectralGrid) -> np.ndarray:
    """Fluid at rest."""
    return np.zeros((3,) + grid.local_spectral_shape, dtype=np.complex128)


def _to_spectral(grid, u, backend):
    r = backend.empty_physical(3)
    r[...] = u
    c = backend.empty_spectral(3)
    backend.forward(r, c)
    c *= 1.0 / grid.n**3
    return np.array(c)


@INITIAL_CONDITIONS.register("random")
def random_from_config(grid: SpectralGrid, ic, backend) -> np.ndarray:
    """:func:`random_isotropic` with the ``initial`` table's ``energy``, ``peak_wavenumber`` and ``seed``."""
    return random_isotropic(grid, ic.energy, ic.peak_wavenumber, ic.seed, backend if grid.is_block else None)


@INITIAL_CONDITIONS.register("taylor_green")
def taylor_green_from_config(grid: SpectralGrid, ic, backend) -> np.ndarray:
    """:func:`taylor_green` with the ``initial`` table's ``velocity``."""
    return taylor_green(grid, ic.velocity, backend)


@INITIAL_CONDITIONS.register("taylor_green_2d")
def taylor_green_2d_from_config(grid: SpectralGrid, ic, backend) -> np.ndarray:
    """:func:`taylor_green_2d` with the ``initial`` table's ``velocity``."""
    return taylor_green_2d(grid, ic.velocity, backend)


@INITIAL_CONDITIONS.register("rest")
def rest_from_config(grid: SpectralGrid, ic, backend) -> np.ndarray:
    """:func:`rest`: the fluid at rest."""
    return rest(grid)
