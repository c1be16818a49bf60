"""Pair statistics of a cloud: the collision kernel as the literature reports it.

Sundaram & Collins (1997, J. Fluid Mech. 335); Wang, Wexler & Zhou (2000,
J. Fluid Mech. 415), spherical formulation. For pairs at separation ``r``
(periodic minimum image), ``w_r = (v_q - v_p) . (x_q - x_p) / r`` the radial
relative velocity (negative: approaching):

- radial distribution function ``g(r) = <pairs in the shell> / (n dV(r))``
  per reference particle, ``n = (N - 1) / L^3``, ``dV`` the shell volume;
- ``<|w_r|>(r)``, the mean of ``|w_r|`` over the pairs in the shell, and the
  PDF of ``w_r`` in the first shell beyond contact;
- the kinetic collision kernel ``Gamma = 2 pi d_p^2 g(d_p) <|w_r|>(d_p)``
  [m^3/s], ``g`` and ``<|w_r|>`` taken in the first shell beyond contact, so
  a particle collides at ``f = n Gamma`` (for a Maxwellian gas of
  per-component variance ``sigma^2`` this is Eq. 45 with ``R_fp = 0``:
  ``<|w_r|> = 2 sigma / sqrt(pi)``).

Each sample takes the particles of the lowest ``reference`` ids as centres
and every particle of the cloud as neighbours (an unbiased estimate at a
fraction of the cost of all pairs), through a cell list of side
``r_max``; samples accumulate over the run after ``pdf_start_time``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..particles.kernels import _local

#: separations in units of d_p: 0 .. 4 in steps of 0.05 (the first bin beyond contact is [1, 1.05))
R_EDGES = np.linspace(0.0, 4.0, 81)
#: radial relative velocity at contact [m/s]
WR_EDGES = np.linspace(-3.0, 3.0, 121)
CONTACT_BIN = 20  # [1.00, 1.05) d_p

PAIR_VARIABLES: dict[str, tuple[str, str]] = {
    "g_contact": ("1", "radial distribution at contact g(d_p): pairs in [d_p, 1.05 d_p) over the uniform count "
                  "(running)"),
    "wr_contact": ("m/s", "mean |w_r| of pairs in [d_p, 1.05 d_p) (running)"),
    "collision_kernel": ("m^3/s", "kinetic collision kernel Gamma = 2 pi d_p^2 g(d_p) <|w_r|>(d_p) (running)"),
    "collision_frequency_kernel": ("1/s", "n Gamma: the collision frequency the pair statistics give (running)"),
}


@njit(cache=True, nogil=True)
def _cells(x, length, nc):
    """Counting sort of particles by cell: ``start`` (nc^3 + 1) and ``order``."""
    n = x.shape[1]
    side = length / nc
    cell = np.empty(n, dtype=np.int64)
    start = np.zeros(nc * nc * nc + 1, dtype=np.int64)
    for p in range(n):
        i = min(int(x[0, p] / side), nc - 1)
        j = min(int(x[1, p] / side), nc - 1)
        k = min(int(x[2, p] / side), nc - 1)
        c = (i * nc + j) * nc + k
        cell[p] = c
        start[c + 1] += 1
    for c in range(nc * nc * nc):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for p in range(n):
        order[fill[cell[p]]] = p
        fill[cell[p]] += 1
    return start, order


#: centre particles per parallel task
CENTRES_PER_TASK = 256


@njit(cache=True, parallel=True, nogil=True)
def pair_histograms(x, v, centres, length, diameter, r_edges, wr_edges, contact_bin, nc, start, order):
    """Per centre particle (indices ``centres``), histograms over all other particles within ``r_edges[-1] d``:
    pair counts and sums of ``|w_r|`` per separation bin (units of ``diameter``), and the ``w_r`` histogram of
    the contact bin. Returns ``(counts (nbins,), wr_sums (nbins,), wr_hist (nwr,))``, tasks of
    :data:`CENTRES_PER_TASK` summed in a fixed order (independent of the thread count)."""
    nb = r_edges.size - 1
    nw = wr_edges.size - 1
    m = centres.size
    tasks = (m + CENTRES_PER_TASK - 1) // CENTRES_PER_TASK
    counts = np.zeros((tasks, nb))
    sums = np.zeros((tasks, nb))
    hist = np.zeros((tasks, nw))
    r_max = r_edges[-1] * diameter
    dr = (r_edges[1] - r_edges[0]) * diameter
    w0 = wr_edges[0]
    dw = wr_edges[1] - wr_edges[0]
    side = length / nc
    half = 0.5 * length
    for t in prange(tasks):
        for a in range(t * CENTRES_PER_TASK, min(m, (t + 1) * CENTRES_PER_TASK)):
            p = centres[a]
            i = min(int(x[0, p] / side), nc - 1)
            j = min(int(x[1, p] / side), nc - 1)
            k = min(int(x[2, p] / side), nc - 1)
            for di in range(-1, 2):
                for dj in range(-1, 2):
                    for dk in range(-1, 2):
                        c = ((_local(i + di, 0, nc, nc) * nc + _local(j + dj, 0, nc, nc)) * nc
                             + _local(k + dk, 0, nc, nc))
                        for s in range(start[c], start[c + 1]):
                            q = order[s]
                            if q == p:
                                continue
                            d0 = x[0, q] - x[0, p]
                            d1 = x[1, q] - x[1, p]
                            d2 = x[2, q] - x[2, p]
                            d0 = d0 - length if d0 > half else (d0 + length if d0 < -half else d0)
                            d1 = d1 - length if d1 > half else (d1 + length if d1 < -half else d1)
                            d2 = d2 - length if d2 > half else (d2 + length if d2 < -half else d2)
                            r = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
                            if r >= r_max or r == 0.0:
                                continue
                            b = int(r / dr)
                            if b >= nb:
                                continue
                            wr = ((v[0, q] - v[0, p]) * d0 + (v[1, q] - v[1, p]) * d1
                                  + (v[2, q] - v[2, p]) * d2) / r
                            counts[t, b] += 1.0
                            sums[t, b] += abs(wr)
                            if b == contact_bin:
                                h = int(math.floor((wr - w0) / dw))
                                if 0 <= h < nw:
                                    hist[t, h] += 1.0
    tc = np.zeros(nb)
    ts = np.zeros(nb)
    th = np.zeros(nw)
    for t in range(tasks):
        tc += counts[t]
        ts += sums[t]
        th += hist[t]
    return tc, ts, th


class PairStatistics:
    """Running pair statistics of one cloud (see the module docstring); ``reference`` centre particles."""

    def __init__(self, diameter: float, length: float, reference: int = 20_000, start_time: float = 0.0):
        self.diameter = float(diameter)
        self.length = float(length)
        self.reference = int(reference)
        self.start_time = float(start_time)
        nb, nw = R_EDGES.size - 1, WR_EDGES.size - 1
        self.counts = np.zeros(nb)
        self.wr_sums = np.zeros(nb)
        self.wr_hist = np.zeros(nw)
        self.centres = 0    # centre particles summed over the samples
        self.density = 0.0  # sum over samples of centres x n

    def sample(self, cloud, time: float) -> None:
        if time < self.start_time or cloud.count < 2:
            return
        r_max = R_EDGES[-1] * self.diameter
        nc = max(3, min(int(self.length // r_max), 256))
        start, order = _cells(cloud.x, self.length, nc)
        centres = np.flatnonzero(cloud.ids < self.reference).astype(np.int64)
        c, s, h = pair_histograms(cloud.x, cloud.v, centres, self.length, self.diameter, R_EDGES, WR_EDGES,
                                  CONTACT_BIN, nc, start, order)
        self.counts += c
        self.wr_sums += s
        self.wr_hist += h
        self.centres += centres.size
        self.density += centres.size * (cloud.count - 1) / self.length**3

    def g(self) -> np.ndarray:
        """``g(r)`` per bin of :data:`R_EDGES` (NaN before any sample)."""
        shell = 4.0 / 3.0 * math.pi * np.diff((R_EDGES * self.diameter) ** 3)
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.counts / (self.density * shell) if self.density > 0 else np.full(shell.size, np.nan)

    def mean_wr(self) -> np.ndarray:
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.counts > 0, self.wr_sums / np.maximum(self.counts, 1), np.nan)

    def compute(self, count: int) -> dict[str, float]:
        g_d = float(self.g()[CONTACT_BIN])
        wr_d = float(self.mean_wr()[CONTACT_BIN])
        gamma = 2.0 * math.pi * self.diameter**2 * g_d * wr_d
        n = (count - 1) / self.length**3
        return {"g_contact": g_d, "wr_contact": wr_d, "collision_kernel": gamma,
                "collision_frequency_kernel": n * gamma}

    def pdf_variables(self) -> dict:
        rc = 0.5 * (R_EDGES[1:] + R_EDGES[:-1])
        wc = 0.5 * (WR_EDGES[1:] + WR_EDGES[:-1])
        total = self.wr_hist.sum()
        pdf = self.wr_hist / (total * np.diff(WR_EDGES)) if total else np.zeros(wc.size)
        return {
            "r_bin": (("r_bin",), rc, {"units": "1", "long_name": "pair separation r / d_p"}),
            "g_r": (("r_bin",), self.g(), {"units": "1", "long_name": "radial distribution function g(r)"}),
            "mean_abs_wr": (("r_bin",), self.mean_wr(), {"units": "m/s", "long_name": "<|w_r|>(r)"}),
            "wr_bin": (("wr_bin",), wc, {"units": "m/s", "long_name": "radial relative velocity w_r"}),
            "pdf_wr_contact": (("wr_bin",), pdf, {"units": "s/m", "long_name": "PDF of w_r at contact, pairs in "
                                                  "[d_p, 1.05 d_p)"}),
        }

    def state(self) -> dict:
        return {"counts": self.counts.copy(), "wr_sums": self.wr_sums.copy(), "wr_hist": self.wr_hist.copy(),
                "centres": self.centres, "density": self.density}

    def load_state(self, d: dict) -> None:
        if not d:  # a checkpoint written before pair statistics were kept: they start now
            return
        self.counts[...] = d["counts"]
        self.wr_sums[...] = d["wr_sums"]
        self.wr_hist[...] = d["wr_hist"]
        self.centres = int(d["centres"])
        self.density = float(d["density"])
