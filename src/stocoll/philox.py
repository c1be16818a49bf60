"""Counter-based random numbers inside Numba kernels: Philox4x32-10 and a ziggurat normal sampler.

A counter-based generator is a keyed bijection of its counter (Salmon et al.,
"Parallel random numbers: as easy as 1, 2, 3", SC'11; the Random123 library):
``philox4x32(ctr, key)`` returns four 32-bit words that are a pure function of a
128-bit counter and a 64-bit key. Kernels key their streams by
``(seed, stream)`` and count by ``(particle id, step, sub-step, draw)``, so a
particle's random numbers do not depend on the thread count, on the order of
the particles in memory, or on which other particles exist, and nothing is
saved in a checkpoint but the seed.

Counter layout used by the collision kernels (``stocoll.philox.counter``):
``c0, c1`` = particle id (low, high 32 bits), ``c2`` = fluid step,
``c3`` = ``sub-step << 12 | draw`` (draw < 4096 per sub-step).

Normals come from Marsaglia & Tsang's ziggurat (J. Stat. Softw. 5(8), 2000;
128 layers) on one 32-bit word each; the rare wedge and tail cases (2.8 % of the words)
draw further words from counters ``draw = 64 + 16 j + t`` of the same
sub-step, so they too are reproducible. Each normal has 16 such counters
before it would reuse its neighbour's (a normal needing more than 16 extra
words has probability below 1e-30).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["philox4x32", "philox_blocks", "uniform", "first_uniforms", "normal", "normals"]

_INL = dict(cache=True, inline="always")

_M0 = np.uint64(0xD2511F53)
_M1 = np.uint64(0xCD9E8D57)
_W0 = np.uint64(0x9E3779B9)
_W1 = np.uint64(0xBB67AE85)
_MASK = np.uint64(0xFFFFFFFF)
_S32 = np.uint64(32)


@njit(**_INL)
def philox4x32(c0, c1, c2, c3, k0, k1):
    """Philox4x32-10 of the counter ``(c0, c1, c2, c3)`` under the key ``(k0, k1)``; all uint64 < 2^32."""
    for _ in range(10):
        p0 = _M0 * c0
        p1 = _M1 * c2
        hi0 = p0 >> _S32
        lo0 = p0 & _MASK
        hi1 = p1 >> _S32
        lo1 = p1 & _MASK
        c0 = hi1 ^ c1 ^ k0
        c1 = lo1
        c2 = hi0 ^ c3 ^ k1
        c3 = lo0
        k0 = (k0 + _W0) & _MASK
        k1 = (k1 + _W1) & _MASK
    return c0, c1, c2, c3


@njit(**_INL)
def counter(pid, step, substep, draw):
    """The counter words of one draw of particle ``pid`` at ``(step, substep)`` (see the module docstring)."""
    p = np.uint64(pid)
    return (p & _MASK, (p >> _S32) & _MASK, np.uint64(step) & _MASK,
            ((np.uint64(substep) << np.uint64(12)) | np.uint64(draw)) & _MASK)


@njit(**_INL)
def uniform(word):
    """A 32-bit word as a uniform number in the open interval (0, 1)."""
    return (float(word) + 0.5) * 2.3283064365386963e-10


@njit(**_INL)
def first_uniforms(ids, step, substep, word, k0, k1, lo, hi, out, row):
    """``out[row, p - lo]``: word ``word`` of the first block (draw 0) of particle ``ids[p]`` at ``(step,
    substep)`` as :func:`uniform`, for ``p`` in ``[lo, hi)``.

    A loop without branches, so the compiler runs it across particles in the vector unit (Philox needs
    only 32 x 32 -> 64-bit products); the same numbers as drawing each particle's block on its own.
    """
    for p in range(lo, hi):
        c0, c1, c2, c3 = counter(ids[p], step, substep, 0)
        r = philox4x32(c0, c1, c2, c3, k0, k1)
        out[row, p - lo] = uniform(r[word])


def _ziggurat_tables():
    """Tables ``kn`` (int64), ``wn``, ``fn`` of the 128-layer normal ziggurat (Marsaglia & Tsang 2000)."""
    m1 = 2147483648.0
    dn = 3.442619855899
    tn = dn
    vn = 9.91256303526217e-3
    kn = np.zeros(128, dtype=np.int64)
    wn = np.zeros(128)
    fn = np.zeros(128)
    q = vn / math.exp(-0.5 * dn * dn)
    kn[0] = int((dn / q) * m1)
    kn[1] = 0
    wn[0] = q / m1
    wn[127] = dn / m1
    fn[0] = 1.0
    fn[127] = math.exp(-0.5 * dn * dn)
    for i in range(126, 0, -1):
        dn = math.sqrt(-2.0 * math.log(vn / dn + math.exp(-0.5 * dn * dn)))
        kn[i + 1] = int((dn / tn) * m1)
        tn = dn
        fn[i] = math.exp(-0.5 * dn * dn)
        wn[i] = dn / m1
    return kn, wn, fn


ZIG_K, ZIG_W, ZIG_F = _ziggurat_tables()
_ZIG_R = 3.442619855899
#: the largest ``|z|`` :func:`normal` can return: the tail's ``R - ln(u) / R`` at the smallest uniform,
#: ``u = 2^-33`` (every other case returns less than ``R``); about 10.09
NORMAL_BOUND = _ZIG_R - math.log(0.5 * 2.3283064365386963e-10) / _ZIG_R


@njit(cache=True)
def _normal_slow(hz, iz, kn, wn, fn, c0, c1, c2, c3base, k0, k1):
    """The ziggurat's wedge and tail cases, with fresh words from counters ``c3base + t``."""
    t = 0
    while True:
        r = philox4x32(c0, c1, c2, c3base + np.uint64(t), k0, k1)
        t += 1
        x = hz * wn[iz]
        if iz == 0:  # base strip: sample the tail beyond R (Marsaglia 1964)
            while True:
                xx = -math.log(uniform(r[0])) / _ZIG_R
                yy = -math.log(uniform(r[1]))
                if yy + yy >= xx * xx:
                    return _ZIG_R + xx if hz > 0 else -_ZIG_R - xx
                r = philox4x32(c0, c1, c2, c3base + np.uint64(t), k0, k1)
                t += 1
        if fn[iz] + uniform(r[2]) * (fn[iz - 1] - fn[iz]) < math.exp(-0.5 * x * x):
            return x
        hz = np.int64(np.int32(np.uint32(r[3])))
        iz = hz & 127
        if abs(hz) < kn[iz]:
            return hz * wn[iz]


@njit(**_INL)
def normal(word, kn, wn, fn, c0, c1, c2, c3base, k0, k1):
    """A standard normal number from one 32-bit ``word``; rare cases draw from counters ``c3base + t``."""
    hz = np.int64(np.int32(np.uint32(word)))
    iz = hz & 127
    if abs(hz) < kn[iz]:
        return hz * wn[iz]
    return _normal_slow(hz, iz, kn, wn, fn, c0, c1, c2, c3base, k0, k1)


@njit(cache=True)
def philox_blocks(counters, key):
    """Philox4x32-10 of each row of ``counters`` (m, 4) under ``key`` (2,); for tests and checks."""
    out = np.empty((counters.shape[0], 4), dtype=np.uint64)
    k0 = np.uint64(key[0])
    k1 = np.uint64(key[1])
    for m in range(counters.shape[0]):
        r = philox4x32(np.uint64(counters[m, 0]), np.uint64(counters[m, 1]), np.uint64(counters[m, 2]),
                       np.uint64(counters[m, 3]), k0, k1)
        for j in range(4):
            out[m, j] = r[j]
    return out


@njit(cache=True)
def normals(count, k0, k1, step):
    """``count`` standard normals, particle ids 0..count-1 at ``step``, sub-step 0 (for tests)."""
    out = np.empty(count)
    kk0 = np.uint64(k0)
    kk1 = np.uint64(k1)
    for p in range(count):
        c0, c1, c2, c3 = counter(p, step, 0, 0)
        r = philox4x32(c0, c1, c2, c3, kk0, kk1)
        out[p] = normal(r[1], ZIG_K, ZIG_W, ZIG_F, c0, c1, c2, c3 + np.uint64(64), kk0, kk1)
    return out
