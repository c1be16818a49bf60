"""Numba kernels of the pseudo-spectral right-hand side.

Pure, typed, allocation-free; no I/O, no config. They are compiled serial and
``nogil``: the backend runs them on slabs of the first grid index (or on
whole components) in its worker threads, next to single-threaded transforms
(see :class:`stocoll.backend.SerialBackend` for why). Shapes: physical fields ``(c, N, N, N)``, spectral fields
``(c, N, N, N//2+1)``, wavevector components 1-D. Symmetric tensors are stored
as five components, see :data:`STRAIN_COMPONENTS` and :func:`momentum_flux`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_FAST = dict(cache=True, parallel=False, fastmath=False, nogil=True)



#: Components of the spectral inputs written by :func:`spectral_input`:
#: 0..2 velocity, 3..7 strain rate (11, 22, 12, 13, 23); S_33 = -S_11 - S_22.
STRAIN_COMPONENTS = ((0, 0), (1, 1), (0, 1), (0, 2), (1, 2))


@njit(**_FAST)
def spectral_input(c, kx, ky, kz, which, out):
    """Write one field to be transformed to physical space into ``out`` (N, N, Nh).

    ``which`` 0..2: velocity component ``c_i``; 3..7: strain rate
    ``S_ij = i (k_j c_i + k_i c_j) / 2`` for ``(ij) = 11, 22, 12, 13, 23``. Only five
    strain components are needed: the flow is solenoidal, so ``S_33 = -S_11 - S_22``.
    ``out`` is scratch for an inverse transform, which may destroy it.
    """
    nx, ny, nz = c.shape[1], c.shape[2], c.shape[3]
    for i in range(nx):
        k1 = kx[i]
        for j in range(ny):
            k2 = ky[j]
            for l in range(nz):
                if which < 3:
                    out[i, j, l] = c[which, i, j, l]
                elif which == 3:
                    out[i, j, l] = 1j * k1 * c[0, i, j, l]
                elif which == 4:
                    out[i, j, l] = 1j * k2 * c[1, i, j, l]
                elif which == 5:
                    out[i, j, l] = 0.5j * (k2 * c[0, i, j, l] + k1 * c[1, i, j, l])
                elif which == 6:
                    out[i, j, l] = 0.5j * (kz[l] * c[0, i, j, l] + k1 * c[2, i, j, l])
                else:
                    out[i, j, l] = 0.5j * (kz[l] * c[1, i, j, l] + k2 * c[2, i, j, l])


@njit(**_FAST)
def momentum_flux(u, s, cdelta2, out, with_strain, planes):
    """Deviatoric-in-the-diagonal momentum flux, five components, at every grid point.

    ``T_ij = u_i u_j - 2 nu_sgs S_ij``; Smagorinsky (paper Eq. 5, kinematic):
    ``nu_sgs = (C_S Delta)^2 sqrt(2 S:S)``, ``cdelta2 = (C_S Delta)^2`` [m^2].
    Stored: ``(T_11 - T_33, T_22 - T_33, T_12, T_13, T_23)``. Subtracting ``T_33``
    from the diagonal changes ``div T`` by the gradient ``grad T_33``, which the
    projection removes, so five transforms do the work of six.

    ``u``: (3, N, N, N) [m/s]; ``s``: (5, N, N, N) [1/s] in the order of
    :data:`STRAIN_COMPONENTS`, may alias ``out`` (each point's strain is read
    before it is overwritten); ``out``: (5, N, N, N) [m^2/s^2].

    ``planes`` (N,) [m/s] gets, while the velocity is at hand, the CFL number's
    ``max (|u_1| + |u_2| + |u_3|)`` over each plane ``i``: per-plane results keep the reduction over slabs
    deterministic; the caller takes their max.
    """
    n0, n1, n2 = u.shape[1], u.shape[2], u.shape[3]
    for i in range(n0):
        m = 0.0
        for j in range(n1):
            for l in range(n2):
                a = u[0, i, j, l]
                b = u[1, i, j, l]
                d = u[2, i, j, l]
                speed = abs(a) + abs(b) + abs(d)
                if speed > m:
                    m = speed
                t11 = a * a
                t22 = b * b
                t33 = d * d
                t12 = a * b
                t13 = a * d
                t23 = b * d
                if with_strain:
                    s11 = s[0, i, j, l]
                    s22 = s[1, i, j, l]
                    s33 = -s11 - s22
                    s12 = s[2, i, j, l]
                    s13 = s[3, i, j, l]
                    s23 = s[4, i, j, l]
                    ss = s11 * s11 + s22 * s22 + s33 * s33 + 2.0 * (s12 * s12 + s13 * s13 + s23 * s23)
                    two_nu = 2.0 * cdelta2 * np.sqrt(2.0 * ss)
                    t11 -= two_nu * s11
                    t22 -= two_nu * s22
                    t33 -= two_nu * s33
                    t12 -= two_nu * s12
                    t13 -= two_nu * s13
                    t23 -= two_nu * s23
                out[0, i, j, l] = t11 - t33
                out[1, i, j, l] = t22 - t33
                out[2, i, j, l] = t12
                out[3, i, j, l] = t13
                out[4, i, j, l] = t23
        planes[i] = m


@njit(**_FAST)
def projected_divergence(t_hat, kx, ky, kz, nx_int, ny_int, nz_int, cutoff, kappa0, scale, out):
    """``N_i = P_ij (-i k_l T_jl) * scale`` on retained modes, 0 elsewhere: the divergence-free nonlinear term.

    ``t_hat``: (5, N, N, Nh), the transforms of :func:`momentum_flux` (``T_33``
    taken as 0, see there). ``P_ij = delta_ij - k_i k_j / k^2`` projects out the
    pressure gradient; ``scale = 1/N^3`` turns the unnormalised forward
    transform into Fourier coefficients. The 2/3 mask (``|n_i| <= cutoff``) and
    ``1/k^2 = 1/(kappa0^2 |n|^2)`` come from the integer wavenumbers
    ``n*_int`` rather than from stored arrays: this kernel is memory-bound.
    ``out``: (3, N, N, Nh).

    Real wavenumbers times complex values are written on the real and imaginary parts: the values of
    complex products with a zero imaginary part, with half the multiplications.
    """
    nx, ny, nz = out.shape[1], out.shape[2], out.shape[3]
    inv_k0sq = 1.0 / (kappa0 * kappa0)
    for i in range(nx):
        k1 = kx[i]
        a = nx_int[i]
        for j in range(ny):
            k2 = ky[j]
            b = ny_int[j]
            for l in range(nz):
                d = nz_int[l]
                if abs(a) > cutoff or abs(b) > cutoff or d > cutoff:
                    out[0, i, j, l] = 0.0
                    out[1, i, j, l] = 0.0
                    out[2, i, j, l] = 0.0
                    continue
                n2 = a * a + b * b + d * d
                ik2 = inv_k0sq / n2 if n2 > 0 else 0.0
                k3 = kz[l]
                t11 = t_hat[0, i, j, l]
                t22 = t_hat[1, i, j, l]
                t12 = t_hat[2, i, j, l]
                t13 = t_hat[3, i, j, l]
                t23 = t_hat[4, i, j, l]
                # -i scale (x + i y) = scale (y - i x)
                x1 = k1 * t11.real + k2 * t12.real + k3 * t13.real
                y1 = k1 * t11.imag + k2 * t12.imag + k3 * t13.imag
                x2 = k1 * t12.real + k2 * t22.real + k3 * t23.real
                y2 = k1 * t12.imag + k2 * t22.imag + k3 * t23.imag
                x3 = k1 * t13.real + k2 * t23.real
                y3 = k1 * t13.imag + k2 * t23.imag
                n1r, n1i = scale * y1, -scale * x1
                n2r, n2i = scale * y2, -scale * x2
                n3r, n3i = scale * y3, -scale * x3
                knr = (k1 * n1r + k2 * n2r + k3 * n3r) * ik2
                kni = (k1 * n1i + k2 * n2i + k3 * n3i) * ik2
                out[0, i, j, l] = complex(n1r - k1 * knr, n1i - k1 * kni)
                out[1, i, j, l] = complex(n2r - k2 * knr, n2i - k2 * kni)
                out[2, i, j, l] = complex(n3r - k3 * knr, n3i - k3 * kni)


@njit(**_FAST)
def add_scaled(out, a, coef):
    """``out += coef * a`` over spectral fields of equal shape (3, N, N, Nh)."""
    nx, ny, nz = out.shape[1], out.shape[2], out.shape[3]
    for i in range(nx):
        for c in range(out.shape[0]):
            for j in range(ny):
                for l in range(nz):
                    out[c, i, j, l] += coef * a[c, i, j, l]


@njit(**_FAST)
def stage_combination(u0, nx_int, ny_int, nz_int, f0, rates, which, weights, nterms, out):
    """Lawson integrating-factor Runge–Kutta combination.

    ``out = f0 * u0 + sum_{t < nterms} weights[t] * rates[which[t]]``, with
    ``f0`` the exact viscous propagator ``exp(-nu k^2 dt_0)`` and ``weights[t]``
    ``dt a_t exp(-nu k^2 dt_t)``, tabulated by the integer ``|n|^2`` (shapes (M,)
    and (nterms, M)): they fit in cache, where per-mode arrays would double the
    memory traffic. ``rates[s]`` is the non-stiff right-hand side of stage ``s``
    ((3, N, N, Nh) complex).
    """
    nx, ny, nz = u0.shape[1], u0.shape[2], u0.shape[3]
    for i in range(nx):
        a = nx_int[i]
        for j in range(ny):
            b = ny_int[j]
            for l in range(nz):
                d = nz_int[l]
                n2 = a * a + b * b + d * d
                e0 = f0[n2]
                # real factors times complex values on the real and imaginary parts (as in projected_divergence)
                v0, v1, v2 = u0[0, i, j, l], u0[1, i, j, l], u0[2, i, j, l]
                a0r, a0i = e0 * v0.real, e0 * v0.imag
                a1r, a1i = e0 * v1.real, e0 * v1.imag
                a2r, a2i = e0 * v2.real, e0 * v2.imag
                for t in range(nterms):
                    g = weights[t, n2]
                    s = which[t]
                    r0, r1, r2 = rates[s, 0, i, j, l], rates[s, 1, i, j, l], rates[s, 2, i, j, l]
                    a0r += g * r0.real
                    a0i += g * r0.imag
                    a1r += g * r1.real
                    a1i += g * r1.imag
                    a2r += g * r2.real
                    a2i += g * r2.imag
                out[0, i, j, l] = complex(a0r, a0i)
                out[1, i, j, l] = complex(a1r, a1i)
                out[2, i, j, l] = complex(a2r, a2i)


@njit(**_FAST)
def plane_weighted_dot(a, b, weight, out):
    """``out[i] = sum_{c,j,l} weight[l] Re(conj(a) b)`` over each plane ``i`` of spectral fields.

    With the half-layout Parseval weight, ``sum(out)`` is ``<a . b>`` in physical
    space (for ``a = b = c``: twice the kinetic energy). Per-plane partial sums,
    added in a fixed order by the caller, keep the result independent of the
    thread count.
    """
    nx, ny, nz = a.shape[1], a.shape[2], a.shape[3]
    for i in range(nx):
        acc = 0.0
        for c in range(a.shape[0]):
            for j in range(ny):
                for l in range(nz):
                    x = a[c, i, j, l]
                    y = b[c, i, j, l]
                    acc += weight[l] * (x.real * y.real + x.imag * y.imag)
        out[i] = acc


@njit(**_FAST)
def plane_weighted_k2_energy(a, k2, weight, out):
    """``out[i] = sum_{c,j,l} weight[l] k^2 |a|^2`` per plane: ``<|grad u|^2>`` after summing."""
    nx, ny, nz = a.shape[1], a.shape[2], a.shape[3]
    for i in range(nx):
        acc = 0.0
        for c in range(a.shape[0]):
            for j in range(ny):
                for l in range(nz):
                    x = a[c, i, j, l]
                    acc += weight[l] * k2[i, j, l] * (x.real * x.real + x.imag * x.imag)
        out[i] = acc
