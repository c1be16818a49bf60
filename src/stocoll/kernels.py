"""The kernel seam: every particle-side Numba kernel is reached through a :class:`~stocoll.kernels.KernelBackend`.

The physics (:mod:`stocoll.particles`, :mod:`stocoll.collisions`) never calls
a particle kernel by import: it is handed a backend with each step
(:class:`~stocoll.particles.cloud.StepContext`) and calls its functions. An
MPI- or GPU-resident backend is one more instance registered in
:data:`KERNEL_BACKENDS` with the same functions, not a branch in every file;
``numerics.kernels`` chooses one. The same seam for transforms is
:mod:`stocoll.backend`.

Functions of a backend (shapes: particles ``(3, n)``; the grid velocity that the push and the
interpolations read is point-major, ``(N, N, N, 4)`` (three components and a zero pad), made once per step by ``point_major``
(``StepContext.points``); the grid that ``spread`` writes is ``(3, N, N, N)``, as the fluid's):

- ``point_major``: the grid velocity ``(3, N, N, N)`` as the push and the interpolations read it, ``(N, N, N, 4)``;
- ``advance``: the push of ``stocoll.particles.kernels.advance``;
- ``interpolate``, ``interpolate_subset``: the fluid velocity at all or some particles;
- ``interpolate_departure``: the field at the semi-Lagrangian departure points ``x - u_f dt`` of the particles;
- ``cell_order``: the permutation that sorts particles by grid cell;
- ``collide_substep``: every hard-sphere contact of a sub-step (``stocoll.collisions.dps.collide_substep``);
- ``worst_overlap``: the largest overlap of a cloud, in diameters;
- ``stochastic_lfa``, ``stochastic_gfa``: fused push and stochastic collisions
  (``stocoll.collisions.stochastic.advance_lfa``, ``stocoll.collisions.stochastic.advance_gfa``);
- ``stochastic_neighbour``, ``neighbour_lists``: fused push and LFA collisions with a real neighbour, and
  the per-cell lists it draws the neighbour from (``stocoll.collisions.neighbour``);
- ``pair_lists``, ``crowded_cells``, ``collide_pairs``, ``moment_sums``: the pair model's cell lists, the
  cells that can hold a pair, its collisions of a sub-step and the cloud's moment sums; ``cell_keys``,
  ``places_of``, ``resort_by_cell``, ``crowded_runs``: its lists after a push made from those of the push
  before (``stocoll.collisions.pairs``);
- ``collide_lfa``, ``collide_gfa``: the stochastic collisions of one sub-step alone, on particles pushed
  by other code (:mod:`stocoll.collide`);
- ``block_counts``: particles in the 3x3x3 grid-cell block around each cell (the LFA's local ``n_p``);
- ``spread``: particle vectors onto the grid with the interpolation's weights (a two-way cloud's drag on
  the fluid, ``stocoll.particles.kernels.spread``); ``midpoints``: the midpoints of the particles' paths
  over a step, where it is spread.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .collisions import cells, dps, frequency, neighbour, pairs, stochastic
from .particles import kernels as particle_kernels
from .registry import Registry

__all__ = ["KERNEL_BACKENDS", "KernelBackend", "kernel_backend"]

KERNEL_BACKENDS = Registry("kernel backend", "numerics.kernels")


@dataclass(frozen=True)
class KernelBackend:
    """A named set of kernels with the signatures of the Numba ones (see the module docstring)."""

    name: str
    point_major: Callable
    advance: Callable
    interpolate: Callable
    interpolate_subset: Callable
    interpolate_departure: Callable
    cell_order: Callable
    collide_substep: Callable
    worst_overlap: Callable
    stochastic_lfa: Callable
    stochastic_gfa: Callable
    stochastic_neighbour: Callable
    neighbour_lists: Callable
    pair_lists: Callable
    crowded_cells: Callable
    cell_keys: Callable
    resort_by_cell: Callable
    places_of: Callable
    crowded_runs: Callable
    collide_pairs: Callable
    moment_sums: Callable
    collide_lfa: Callable
    collide_gfa: Callable
    block_counts: Callable
    spread: Callable
    midpoints: Callable

    def __repr__(self) -> str:
        return f"KernelBackend({self.name!r})"


NUMBA = KERNEL_BACKENDS.register("numba", KernelBackend(
    name="numba",
    point_major=particle_kernels.point_major,
    advance=particle_kernels.advance,
    interpolate=particle_kernels.interpolate,
    interpolate_subset=particle_kernels.interpolate_subset,
    interpolate_departure=particle_kernels.interpolate_departure,
    cell_order=particle_kernels.cell_order,
    collide_substep=dps.collide_substep,
    worst_overlap=dps.worst_overlap,
    stochastic_lfa=stochastic.advance_lfa,
    stochastic_gfa=stochastic.advance_gfa,
    stochastic_neighbour=neighbour.advance_neighbour,
    neighbour_lists=neighbour.neighbour_lists,
    pair_lists=pairs.pair_lists,
    crowded_cells=pairs.crowded_cells,
    cell_keys=cells.cell_keys,
    resort_by_cell=cells.resort_by_cell,
    places_of=cells.places_of,
    crowded_runs=cells.crowded_runs,
    collide_pairs=pairs.collide_pairs,
    moment_sums=pairs.moment_sums,
    collide_lfa=stochastic.collide_lfa,
    collide_gfa=stochastic.collide_gfa,
    block_counts=frequency.block_counts,
    spread=particle_kernels.spread,
    midpoints=particle_kernels.midpoints,
))


def kernel_backend(name: str = "numba") -> KernelBackend:
    """The registered kernel backend ``name``."""
    return KERNEL_BACKENDS.resolve(name)
