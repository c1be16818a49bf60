"""Collision frequency of the stochastic models (paper Sect. 3.2–3.4, Eqs. 36–46).

- Radial distribution at contact ``g0`` (:data:`G0_MODELS`): ``one`` (the
  paper), or Carnahan–Starling ``g0 = (1 - alpha/2) / (1 - alpha)^3`` at the
  cloud's volume fraction ``alpha``.
- Local frequency algorithm (LFA, Eq. 36): ``f_c = g0 pi d_p^2 n_p(x1) |v1 - v2|``
  for each real particle and its generated partner; ``n_p(x1)`` from the
  particles in the 3x3x3 block of grid cells around ``x1``
  (:func:`block_counts`), or the global ``n_p``.
- Global frequency algorithm (GFA, Eq. 45):
  ``f_c = 4 sqrt(pi) g0 d_p^2 n_p sigma_p sqrt(1 - R_fp^2)``, the same for every
  particle (``R_fp = 0`` is Abrahamson's Eq. 42).
- Probability of a collision in a sub-step of ``dt`` (Eq. 46): ``P = 1 - exp(-f_c dt)``.
  Counting at most one collision per particle and sub-step makes the
  measured frequency ``P/dt = f_c (1 - f_c dt/2 + ...)``; hence the paper's
  condition ``dt < tau_c / 10`` (``tau_c = 1/f_c``), warned about when broken.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..particles.kernels import _local, whole_frame
from ..registry import Registry

#: radial distribution at contact: name -> function of the volume fraction ``alpha`` in [0, 1)
G0_MODELS = Registry("g0 model", "stochastic.g0")


@G0_MODELS.register("one")
def g0_one(alpha: float) -> float:
    """``g0 = 1`` whatever the volume fraction ``alpha`` (the paper's choice: a dilute gas)."""
    return 1.0


@G0_MODELS.register("carnahan_starling")
def g0_carnahan_starling(alpha: float) -> float:
    """Carnahan–Starling ``g0 = (1 - alpha/2) / (1 - alpha)^3`` at the volume fraction ``alpha`` in [0, 1)."""
    return (1.0 - 0.5 * alpha) / (1.0 - alpha) ** 3


#: frequency algorithms: name -> class (:class:`LocalFrequency`, :class:`GlobalFrequency`)
FREQUENCY_ALGORITHMS = Registry("collision frequency algorithm", "stochastic.frequency")


def radial_distribution(model: str, alpha: float) -> float:
    """``g0`` at contact for the volume fraction ``alpha`` in [0, 1) (:data:`G0_MODELS`)."""
    return G0_MODELS.resolve(model)(alpha)


@njit(cache=True, inline="always")
def block_number_density(weight, count, own, inv_block_volume):
    """The LFA's local ``n_p`` [1/m^3] (Eq. 36) from a 3x3x3 block's ``count`` of parcels of ``weight`` real
    particles each, ``inv_block_volume = 1 / (27 dx^3)`` [1/m^3], without ``own`` (1 for a particle's own
    parcel, 0 for another class's block): its ``W - 1`` siblings stand where it does, so are not partners."""
    return weight * max(count - own, 0.0) * inv_block_volume


@FREQUENCY_ALGORITHMS.register("lfa")
class LocalFrequency:
    """LFA (Eq. 36): a partner for every particle and sub-step, accepted with ``1 - exp(-f_c dt)``,
    ``f_c = g0 pi d_p^2 n_p(x1) |v1 - v2|``; ``n_p`` local (3x3x3 grid cells) or global.

    ``kernel`` names the kernel-backend function that runs it
    (``stocoll.collisions.stochastic.advance_lfa``).
    """

    name = "lfa"
    kernel = "stochastic_lfa"
    collision_kernel = "collide_lfa"

    def __init__(self, number_density: str = "local"):
        self.local = number_density == "local"

    def describe(self) -> str:
        """``LFA`` and whether ``n_p`` is local (3x3x3 grid cells) or global."""
        return f"LFA ({'local' if self.local else 'global'} n_p)"

    def capacity_guess(self, gfa_probability: float, last_probability: float) -> float:
        """Collision probability per sub-step to size the record buffer: the last measured one counts."""
        return max(last_probability, gfa_probability)

    def frequency(self, gfa_frequency: float, measured: float) -> float:
        """The frequency [1/s] to compare with the sub-step (``dt < tau_c / 10``): the measured one."""
        return measured

    def kernel_arguments(self, model) -> tuple:
        """The kernel's own arguments: ``(g0 pi d^2 dt, global n_p, weight, 1 / (27 dx^3), largest n_p)``, the
        block counts (empty unless the local ``n_p`` is used), their frame (``block_counts``), and the model's
        ``rate_arguments()`` (what its partner is conditioned on besides ``u_f``)."""
        return (*self._density_arguments(model), *model.rate_arguments())

    def _density_arguments(self, model) -> tuple:
        weight = float(model.settings.weight)
        largest = model.number_density
        if model.counts.shape[1] > 0:
            # the kernel's local n_p of the fullest block, by the same operations (stochastic._lfa_threshold)
            largest = block_number_density(weight, float(model.counts[0].max()), 1.0, model.inv_block_volume)
        return ((model.g0 * math.pi * model.diameter**2 * model.dtp, model.number_density, weight,
                 model.inv_block_volume, largest), model.counts, model.count_frame)

    def collision_arguments(self, model) -> tuple:
        """The collision-only kernel's own arguments: the grid's ``N / L`` and ``N``, the number density's
        arguments and the block counts (those of :meth:`kernel_arguments` without the model's)."""
        return (model.n / model.length, model.n, *self._density_arguments(model))


@FREQUENCY_ALGORITHMS.register("gfa")
class GlobalFrequency:
    """GFA (Eq. 45): one ``P = 1 - exp(-f_c dt)`` for the cloud; a partner only for accepted collisions
    (``stocoll.collisions.stochastic.advance_gfa``)."""

    name = "gfa"
    kernel = "stochastic_gfa"
    collision_kernel = "collide_gfa"
    local = False

    def __init__(self, number_density: str = "global"):
        pass  # n_p is the cloud's: the LFA's local option does not apply

    def describe(self) -> str:
        """``GFA``."""
        return "GFA"

    def capacity_guess(self, gfa_probability: float, last_probability: float) -> float:
        """Collision probability per sub-step to size the record buffer: the GFA's ``P`` (Eq. 46)."""
        return gfa_probability

    def frequency(self, gfa_frequency: float, measured: float) -> float:
        """The frequency [1/s] to compare with the sub-step (``dt < tau_c / 10``): the GFA's (Eq. 45)."""
        return gfa_frequency

    def kernel_arguments(self, model) -> tuple:
        """The kernel's own arguments: none (the GFA's ``P`` is in the model's coefficients)."""
        return ()

    def collision_arguments(self, model) -> tuple:
        """The collision-only kernel's own arguments: none."""
        return ()


def gfa_frequency(g0: float, diameter: float, number_density: float, sigma_p2: float, r_fp: float) -> float:
    """Eq. 45 [1/s]: ``4 sqrt(pi) g0 d^2 n sigma_p sqrt(1 - R_fp^2)``."""
    return 4.0 * math.sqrt(math.pi) * g0 * diameter**2 * number_density * math.sqrt(max(sigma_p2, 0.0)) * \
        math.sqrt(max(1.0 - r_fp * r_fp, 0.0))


def contact_values(model: str, diameters, number_densities) -> np.ndarray:
    """Radial distribution at contact ``g_ik`` (K, K) of a mixture of spheres of ``diameters`` (K,) [m] at
    ``number_densities`` (K,) [1/m^3].

    ``one``: all 1. ``carnahan_starling``: its mixture form, Boublík–Mansoori–Carnahan–Starling–Leland
    (Boublík 1970; Mansoori et al. 1971),
    ``g_ik = 1/(1 - xi_3) + 3 xi_2 D_ik / (1 - xi_3)^2 + 2 xi_2^2 D_ik^2 / (1 - xi_3)^3``,
    ``D_ik = d_i d_k / (d_i + d_k)``, ``xi_m = (pi/6) sum_j n_j d_j^m``; one size gives Carnahan–Starling.
    """
    d = np.asarray(diameters, dtype=np.float64)
    n = np.asarray(number_densities, dtype=np.float64)
    if G0_MODELS.resolve(model) is g0_one:
        return np.ones((d.size, d.size))
    if G0_MODELS.resolve(model) is not g0_carnahan_starling:
        raise ValueError(f"g0 model {model!r} has no mixture form (allowed for size classes: 'one', "
                         f"'carnahan_starling')")
    xi2 = math.pi / 6.0 * float(np.sum(n * d**2))
    xi3 = math.pi / 6.0 * float(np.sum(n * d**3))
    big = d[:, None] * d[None, :] / (d[:, None] + d[None, :])
    one = 1.0 - xi3
    return 1.0 / one + 3.0 * xi2 * big / one**2 + 2.0 * xi2**2 * big**2 / one**3


def pair_frequency(g: float, distance: float, partner_density: float, sigma_1_2: float, sigma_2_2: float,
                   r_fp_1: float, r_fp_2: float) -> float:
    """Eq. 45 for a pair of size classes [1/s]: the collisions per second of a particle of class 1 with partners
    of class 2, ``g pi d_12^2 n_2 <|w|>``, ``<|w|> = sqrt(8/pi) sigma_w`` of a Gaussian relative velocity with
    ``sigma_w^2 = sigma_1^2 + sigma_2^2 - 2 R_fp,1 R_fp,2 sigma_1 sigma_2`` (the classes correlated through the
    fluid they see only, as Eq. 45 assumes within one class: one class gives Eq. 45)."""
    s1 = math.sqrt(max(sigma_1_2, 0.0))
    s2 = math.sqrt(max(sigma_2_2, 0.0))
    var = max(s1 * s1 + s2 * s2 - 2.0 * r_fp_1 * r_fp_2 * s1 * s2, 0.0)
    return g * math.pi * distance**2 * partner_density * math.sqrt(8.0 / math.pi) * math.sqrt(var)


def collision_probability(frequency: float, dt: float) -> float:
    """Eq. 46: ``1 - exp(-f_c dt)``."""
    return -math.expm1(-frequency * dt)


@njit(cache=True, nogil=True)
def _histogram(x, inv_dx, frame, counts):
    """``counts[cell] = `` particles of ``x`` in each grid cell, the cells held as ``frame`` says
    (``stocoll.particles.kernels._local``)."""
    counts[...] = 0
    n = frame[0]
    m0, m1, m2 = counts.shape
    for p in range(x.shape[1]):
        i = _local(min(int(x[0, p] * inv_dx), n - 1), frame[1], m0, n)
        j = _local(min(int(x[1, p] * inv_dx), n - 1), frame[2], m1, n)
        k = _local(min(int(x[2, p] * inv_dx), n - 1), frame[3], m2, n)
        counts[i, j, k] += 1


@njit(cache=True, parallel=True, nogil=True)
def _box3(src, dst, axis):
    """``dst = src`` summed over the three neighbouring cells along ``axis`` (periodic in the array's own
    extent: exact along a whole periodic axis; along a rank's split axis the first and last cells are
    wrong and never read)."""
    m0, m1, m2 = src.shape
    for i in prange(m0):
        for j in range(m1):
            for k in range(m2):
                if axis == 0:
                    dst[i, j, k] = src[(i - 1) % m0, j, k] + src[i, j, k] + src[(i + 1) % m0, j, k]
                elif axis == 1:
                    dst[i, j, k] = src[i, (j - 1) % m1, k] + src[i, j, k] + src[i, (j + 1) % m1, k]
                else:
                    dst[i, j, k] = src[i, j, (k - 1) % m2] + src[i, j, k] + src[i, j, (k + 1) % m2]


#: ghost cells each side of a rank's block for the block counts: a particle may stand one cell outside its
#: block within a fluid step, and its 3x3x3 block reaches one more
COUNT_GHOST_CELLS = 2


def block_counts(x: np.ndarray, length: float, n: int, work: np.ndarray | None = None,
                 out: np.ndarray | None = None, domain=None) -> tuple[np.ndarray, np.ndarray]:
    """Particles in the 3x3x3 block of grid cells around each cell (paper Fig. 5): ``(counts, frame)``.

    ``x`` (3, m) positions in [0, L); cell ``(i, j, k)`` spans ``[i dx, (i+1) dx)``... A particle in cell
    ``c`` sees ``n_p = (counts[c] - 1) / (27 dx^3)`` (itself excluded), ``counts`` int32 indexed through
    ``frame`` as the velocity is (``stocoll.particles.kernels._local``). One rank: the whole grid,
    ``(n, n, n)`` and the whole frame. On MPI ranks (``domain`` a
    :class:`~stocoll.particles.domain.BlockDomain`): the rank's block with ``COUNT_GHOST_CELLS`` (2) ghost
    cells each side of its split axes, the particles of every rank counted (each rank's per-cell counts
    exchanged with its neighbours, :meth:`~stocoll.particles.domain.BlockDomain.sum_ghost_layers`): the
    counts of one rank for every cell a particle of this rank can stand in within a fluid step, at the
    memory and traffic of a ghost layer. ``work`` and ``out`` may be given (of the shape returned) to avoid
    allocating.
    """
    if domain is None or domain.ranks == 1:
        shape, frame = (n, n, n), whole_frame(n)
    else:
        shape, frame = domain.cell_frame(COUNT_GHOST_CELLS)
    if work is None or work.shape != shape:
        work = np.empty(shape, dtype=np.int32)
    if out is None or out.shape != shape:
        out = np.empty(shape, dtype=np.int32)
    _histogram(x, n / length, frame, out)
    if domain is not None and domain.ranks > 1:
        domain.sum_ghost_layers(out, COUNT_GHOST_CELLS, COUNT_GHOST_CELLS)
    _box3(out, work, 0)
    _box3(work, out, 1)
    _box3(out, work, 2)
    out[...] = work
    return out, frame
