"""Binary, instantaneous hard-sphere collisions (paper Eqs. 11–12; ``equations.md`` section 4).

For two spheres in contact with unit normal ``k = (x2 - x1) / |x2 - x1|`` (from 1
to 2) and relative velocity ``w = v1 - v2``, frictionless, restitution ``e_c``:

    J  = (1 + e_c) m1 m2 / (m1 + m2) (w . k)        (impulse, only if w . k > 0: approaching)
    v1' = v1 - J / m1 k,    v2' = v2 + J / m2 k.

For equal masses ``v1' = v1 - (1 + e_c)/2 (w.k) k`` and ``v2' = v2 + (1 + e_c)/2 (w.k) k``.
**Sign trap**: the paper prints these with the signs the other way round for
``w = v1 - v2``; as printed, the update would pump energy in. The form here
conserves momentum exactly, conserves kinetic energy for ``e_c = 1``, removes
``(1 - e_c^2) m1 m2 / (m1 + m2) (w.k)^2 / 2`` otherwise, and reverses the
normal relative velocity scaled by ``e_c`` so the pair separates.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def collide_pair(v1, v2, k, m1, m2, restitution):
    """Post-collision velocities ``(v1', v2')`` as 3-tuples; unchanged if the pair is not approaching.

    ``v1``, ``v2``: 3-tuples [m/s]; ``k``: unit normal from 1 to 2; ``m1``, ``m2``: masses
    (any consistent unit; only their ratio matters); ``restitution``: ``e_c`` in [0, 1].
    """
    wk = (v1[0] - v2[0]) * k[0] + (v1[1] - v2[1]) * k[1] + (v1[2] - v2[2]) * k[2]
    if wk <= 0.0:
        return v1, v2
    # m1 * m2 first: the impulse is then the same to the last bit with the pair's roles swapped (ranks that
    # number a pair in the other order resolve it alike)
    j = (1.0 + restitution) * (m1 * m2) / (m1 + m2) * wk
    a = j / m1
    b = j / m2
    return ((v1[0] - a * k[0], v1[1] - a * k[1], v1[2] - a * k[2]),
            (v2[0] + b * k[0], v2[1] + b * k[1], v2[2] + b * k[2]))


#: approach directions within this cosine of tangential count as tangential (no contact)
TANGENTIAL = 1e-9


#: relative margin on the squared contact distance in :func:`may_touch`, far above round-off (1e-16) so a
#: pair it rules out is one :func:`contact_time` rules out too, and far below any physical gap
MAY_TOUCH_MARGIN = 1e-6


@njit(cache=True, inline="always")
def may_touch(r, w, distance, horizon):
    """False when two spheres moving apart by ``r + w t`` cannot touch in ``[0, horizon]``: a cheap test
    before :func:`contact_time`, with one branch that far pairs take alike.

    ``|r + w t|^2 = |r|^2 + 2 (r.w) t + |w|^2 t^2 >= |r|^2 + 2 min(r.w, 0) horizon`` for ``t`` in
    ``[0, horizon]``; when that bound exceeds ``distance^2`` (with the relative margin
    ``MAY_TOUCH_MARGIN``), :func:`contact_time` returns -1, so skipping it changes no result.
    """
    b = r[0] * w[0] + r[1] * w[1] + r[2] * w[2]
    rr = r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
    return rr + 2.0 * min(b, 0.0) * horizon <= (1.0 + MAY_TOUCH_MARGIN) * distance * distance


@njit(cache=True, inline="always")
def contact_time(r, w, distance, horizon):
    """Time in ``[0, horizon]`` at which two spheres moving apart by ``r + w t`` first touch, or -1.

    ``r = x2 - x1`` (minimum image) [m], ``w = v2 - v1`` [m/s] (velocity of 2 relative to 1),
    ``distance`` the contact distance ``(d1 + d2)/2`` [m]. Solves
    ``|r + w t|^2 = distance^2`` for its first root; a pair already overlapping
    and approaching gives 0 (the caller resolves it at once), a receding or
    missing pair gives -1. Uses the numerically stable root formula.
    """
    b = r[0] * w[0] + r[1] * w[1] + r[2] * w[2]  # half the linear coefficient
    if b >= 0.0:
        return -1.0  # receding (or tangential): no future contact
    rr = r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
    a = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    if b * b <= TANGENTIAL**2 * a * rr:
        # tangential to round-off: after a perfectly inelastic collision (e_c = 0) the normal relative
        # velocity is zero up to round-off, and its sign must not start an endless chain of collisions
        return -1.0
    c = rr - distance * distance
    if c <= 0.0:
        return 0.0  # overlapping and approaching
    disc = b * b - a * c
    if disc < 0.0:
        return -1.0  # passes by
    t = c / (-b + math.sqrt(disc))  # smaller root, written to avoid cancellation
    return t if t <= horizon else -1.0
