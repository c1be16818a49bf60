"""Explicit Runge–Kutta schemes with an exact integrating factor for viscosity.

The spectral equation is ``dc/dt = -nu k^2 c + N(c, t)``. With the integrating
factor ``E(s) = exp(-nu k^2 s)`` the Lawson form of an explicit Runge–Kutta
tableau ``(a, b, c)`` reads

    U_i     = E(c_i h) c_n + h sum_{j<i} a_ij E((c_i - c_j) h) N(U_j),
    c_{n+1} = E(h) c_n     + h sum_j     b_j  E((1 - c_j) h)   N(U_j),

so molecular viscosity is integrated exactly and the scheme keeps the order of
the tableau for the non-stiff part (Lawson 1967). A decaying Taylor–Green
mode, whose nonlinear term is a pure gradient, is therefore reproduced to
round-off for any step.

Schemes are components chosen by name (:data:`SCHEMES`).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..registry import Registry

import numpy as np


@dataclass(frozen=True)
class ButcherTableau:
    """An explicit Runge–Kutta tableau.

    ``imaginary_stability`` is the extent of the stability region on the
    imaginary axis, ``|z| <= imaginary_stability`` for ``z = i omega h``; it sets
    the advective CFL bound.
    """

    name: str
    a: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    c: tuple[float, ...]
    order: int
    imaginary_stability: float
    reference: str

    @property
    def stages(self) -> int:
        """Number of stages of the scheme."""
        return len(self.b)

    def check(self) -> None:
        """Order conditions up to 3 and row sums (used by the tests)."""
        a = np.zeros((self.stages, self.stages))
        for i, row in enumerate(self.a):
            a[i, : len(row)] = row
        b, c = np.array(self.b), np.array(self.c)
        assert np.allclose(a.sum(axis=1), c)
        assert np.isclose(b.sum(), 1.0)
        if self.order >= 2:
            assert np.isclose(b @ c, 0.5)
        if self.order >= 3:
            assert np.isclose(b @ c**2, 1 / 3)
            assert np.isclose(b @ a @ c, 1 / 6)


#: Wray's low-storage third-order scheme (Spalart, Moser & Rogers 1991), common in spectral DNS.
RK3 = ButcherTableau(
    name="RK3",
    a=((), (8 / 15,), (1 / 4, 5 / 12)),
    b=(1 / 4, 0.0, 3 / 4),
    c=(0.0, 8 / 15, 2 / 3),
    order=3,
    imaginary_stability=np.sqrt(3.0),
    reference="Spalart, Moser & Rogers (1991), J. Comput. Phys. 96, 297",
)

#: The classical fourth-order scheme.
RK4 = ButcherTableau(
    name="RK4",
    a=((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)),
    b=(1 / 6, 1 / 3, 1 / 3, 1 / 6),
    c=(0.0, 0.5, 0.5, 1.0),
    order=4,
    imaginary_stability=2.0 * np.sqrt(2.0),
    reference="Kutta (1901)",
)

#: explicit Runge–Kutta tableaux: name -> :class:`ButcherTableau`
SCHEMES = Registry("time stepper", "numerics.scheme")
SCHEMES.register("RK3", RK3)
SCHEMES.register("RK4", RK4)


class IntegratingFactorRK:
    """Precomputed propagators of a tableau for a fixed step and viscosity.

    Attributes
    ----------
    stage_factors : list of (f0, which, weights, n)
        For stage ``i`` (and for the final combination, index ``stages``):
        ``f0 = E(c_i h)`` and, for the ``n`` earlier stages ``which`` with a
        non-zero coefficient, ``weights`` (n, M), the propagators ``E((c_i - c_j) h)``
        times ``h a_ij``, such that the stage value is ``f0 c_n + sum_t weights[t] N_which[t]``.
        Both are tabulated by the integer ``|n|^2 = 0 .. M-1``
        (``k^2 = kappa0^2 |n|^2``).
    """

    def __init__(self, tableau: ButcherTableau, kappa0: float, max_n2: int, viscosity: float, dt: float):
        self.tableau = tableau
        self.dt = float(dt)
        s = tableau.stages
        rows = [tuple(r) for r in tableau.a] + [tuple(tableau.b)]
        cs = list(tableau.c) + [1.0]
        k2 = kappa0**2 * np.arange(max_n2 + 1, dtype=float)

        def E(tau):
            return np.exp(-viscosity * k2 * tau)

        self.stage_factors = []
        for i in range(s + 1):
            ci = cs[i]
            terms = [j for j, a in enumerate(rows[i]) if a != 0.0]  # zero weights cost nothing
            n = len(terms)
            factors = np.empty((max(n, 1), k2.size))
            coefs = np.zeros(max(n, 1))
            which = np.zeros(max(n, 1), dtype=np.int64)
            for t, j in enumerate(terms):
                factors[t] = E((ci - tableau.c[j]) * dt)
                coefs[t] = dt * rows[i][j]
                which[t] = j
            # the product tabulated once: the combination reads one weight per mode and earlier stage
            self.stage_factors.append((E(ci * dt), which, coefs[:, None] * factors, n))


def cfl_bound(tableau: ButcherTableau, grid) -> float:
    """Linear advective stability bound of ``dt max(|u|+|v|+|w|) / dx`` for ``tableau`` on ``grid``.

    A Fourier mode ``k`` advected by ``u`` has the eigenvalue ``i k.u``, at most
    ``i kmax (|u|+|v|+|w|)`` with ``kmax dx = 2 pi / 3 * (2 cutoff / N)`` after
    dealiasing; the scheme is stable while that stays inside its
    imaginary-axis interval.
    """
    return tableau.imaginary_stability / (grid.kmax_dealiased * grid.box.spacing)
