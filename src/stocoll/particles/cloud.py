"""A cloud of inertial point particles: state as a structure of arrays, and its initial conditions.

Particle motion follows the paper's Eqs. 6–10 (see :func:`stocoll.particles.kernels.advance`).
Memory: position, velocity and fluid velocity seen (9 float64), id (int64) and
the two per-particle coefficients of the kernels (2 float64): 96 bytes per
particle, plus 8 bytes per particle transiently when re-sorting.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..rng import philox
from . import kernels

#: component registries: config name -> kernel code
INTERPOLATIONS = {"trilinear": kernels.TRILINEAR, "tricubic": kernels.TRICUBIC}
DRAG_LAWS = {"stokes": kernels.STOKES, "schiller_naumann": kernels.SCHILLER_NAUMANN}
INTEGRATORS = {"verlet": kernels.VERLET, "exponential": kernels.EXPONENTIAL}


def particle_count(volume_fraction: float, box_length: float, diameter: float) -> int:
    """``N = alpha_p L^3 / (pi d^3 / 6)``, rounded to the nearest integer."""
    return int(round(volume_fraction * box_length**3 / (np.pi * diameter**3 / 6.0)))


@dataclass(eq=False)
class ParticleCloud:
    """Monodisperse inertial particles (one cloud), structure of arrays.

    Attributes
    ----------
    x, v, uf : (3, n) float64
        Position in [0, L)^3 [m], velocity [m/s], fluid velocity seen (interpolated,
        undisturbed) [m/s].
    ids : (n,) int64
        Identity, kept through re-sorting (for random streams and tracking).
    diameter, density : float
        ``d_p`` [m], ``rho_p`` [kg/m^3].
    """

    x: np.ndarray
    v: np.ndarray
    uf: np.ndarray
    ids: np.ndarray
    diameter: float
    density: float
    name: str = "particles"
    inv_tau_stokes: np.ndarray = field(init=False, repr=False)
    re_coef: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        n = self.ids.size
        for a, nm in ((self.x, "x"), (self.v, "v"), (self.uf, "uf")):
            if a.shape != (3, n):
                raise ValueError(f"particle array {nm} has shape {a.shape}, expected (3, {n})")
        self.inv_tau_stokes = np.empty(n)
        self.re_coef = np.empty(n)

    @property
    def count(self) -> int:
        return int(self.ids.size)

    def set_fluid(self, density: float, viscosity: float) -> None:
        """Per-particle kernel coefficients from the fluid: ``18 mu / (rho_p d^2)``, ``rho_f d / mu``."""
        self.inv_tau_stokes[:] = 18.0 * viscosity / (self.density * self.diameter**2)
        self.re_coef[:] = density * self.diameter / viscosity if viscosity > 0 else 0.0

    def stokes_time(self, viscosity: float) -> float:
        """``tau_p`` for ``f_D = 1``: ``rho_p d^2 / (18 mu_f)`` [s]."""
        return self.density * self.diameter**2 / (18.0 * viscosity)

    def sort_by_cell(self, grid_points: int, box_length: float) -> None:
        """Reorder all arrays by grid cell (O(n), stable): interpolation then reads from cache."""
        order = kernels.cell_order(self.x, grid_points / box_length, grid_points)
        for name in ("x", "v", "uf"):
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[:, order]))
        self.ids = self.ids[order]
        self.inv_tau_stokes = self.inv_tau_stokes[order]
        self.re_coef = self.re_coef[order]

    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.x, self.v, self.uf, self.ids, self.inv_tau_stokes, self.re_coef))


def random_positions(count: int, box_length: float, diameter: float, seed: int) -> np.ndarray:
    """``count`` uniformly random, non-overlapping sphere centres in the periodic cube, (3, count) [m].

    Random sequential addition; raises ``ValueError`` with the numbers when the
    spheres cannot be placed (beyond about 30 % volume fraction the method jams).
    """
    if count < 0:
        raise ValueError(f"particle count = {count}: must be >= 0")
    if diameter <= 0 or box_length <= 0:
        raise ValueError(f"diameter = {diameter}, box length = {box_length}: both must be > 0 [m]")
    alpha = count * np.pi * diameter**3 / 6.0 / box_length**3
    if alpha > 0.3:
        raise ValueError(f"{count} particles of diameter {diameter:g} m fill {alpha:.3f} of the box: random "
                         f"sequential addition cannot place more than about 0.3 (allowed: volume fraction <= 0.3)")
    cells = int(box_length // diameter)
    if cells < 3:
        raise ValueError(f"particle diameter = {diameter:g} m: must be at most a third of the box length "
                         f"{box_length:g} m")
    cells = min(cells, 256)
    rng = philox(seed)
    pos = np.empty((3, 0))
    tries = 0
    while pos.shape[1] < count:
        batch = rng.random((max(2 * (count - pos.shape[1]), 1024), 3))
        got, used = kernels.random_nonoverlapping(np.concatenate([pos.T / box_length, batch]), box_length,
                                                  diameter, cells, count)
        tries += used - pos.shape[1]
        if got.shape[1] == pos.shape[1] or tries > 50 * count + 10_000:
            raise ValueError(f"could place only {got.shape[1]} of {count} non-overlapping particles "
                             f"(volume fraction {alpha:.3f}) after {tries} tries")
        pos = got
    return pos


def make_cloud(count: int, box_length: float, diameter: float, density: float, seed: int,
               name: str = "particles") -> ParticleCloud:
    """A cloud at rest at random non-overlapping positions (velocities are set by the caller)."""
    x = random_positions(count, box_length, diameter, seed)
    z = np.zeros_like(x)
    return ParticleCloud(x=x, v=z.copy(), uf=z.copy(), ids=np.arange(count, dtype=np.int64), diameter=diameter,
                         density=density, name=name)
