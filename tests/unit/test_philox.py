"""Counter-based random numbers: Philox4x32-10 against Random123's known answers; ziggurat normals."""

import numpy as np
import pytest
from scipy import stats

from stocoll.philox import normals, philox_blocks

# Random123 kat_vectors, "philox4x32 10": counter (4 words), key (2 words) -> output (4 words)
KAT = [
    ((0, 0, 0, 0), (0, 0), (0x6627E8D5, 0xE169C58D, 0xBC57AC4C, 0x9B00DBD8)),
    ((0xFFFFFFFF,) * 4, (0xFFFFFFFF,) * 2, (0x408F276D, 0x41C83B0E, 0xA20BC7C6, 0x6D5451FD)),
    ((0x243F6A88, 0x85A308D3, 0x13198A2E, 0x03707344), (0xA4093822, 0x299F31D0),
     (0xD16CFE09, 0x94FDCCEB, 0x5001E420, 0x24126EA1)),
]


@pytest.mark.parametrize("ctr,key,expected", KAT)
def test_philox_known_answers(ctr, key, expected):
    out = philox_blocks(np.array([ctr], dtype=np.uint64), np.array(key, dtype=np.uint64))
    assert tuple(int(w) for w in out[0]) == expected


def test_ziggurat_normals_are_standard_normal():
    n = 1_000_000
    z = normals(n, 5, 7, 3)
    # mean and variance within 4 standard errors
    assert abs(z.mean()) < 4 / np.sqrt(n)
    assert abs(z.var() - 1) < 4 * np.sqrt(2 / n)
    assert stats.kstest(z, "norm").pvalue > 1e-3
    # the tails (wedge and tail code paths): |z| > 3 and > 3.5 (beyond the base strip edge r = 3.44)
    for t in (3.0, 3.5):
        expected = 2 * stats.norm.sf(t) * n
        assert abs(np.sum(np.abs(z) > t) - expected) < 4 * np.sqrt(expected)


def test_streams_differ_by_key_and_step_and_are_uncorrelated():
    a = normals(200_000, 5, 7, 3)
    b = normals(200_000, 5, 7, 4)
    c = normals(200_000, 6, 7, 3)
    assert np.array_equal(a, normals(200_000, 5, 7, 3))  # a pure function of key and counter
    for other in (b, c):
        assert abs(np.corrcoef(a, other)[0, 1]) < 4 / np.sqrt(a.size)
