"""Batch-means standard errors against the exact variance of a mean of independent and of AR(1) samples."""

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from stocoll.statistics.errors import block_standard_error


def _mean_variance(n: int, phi: float) -> float:
    """Exact variance of the mean of ``n`` consecutive samples of a stationary AR(1) of unit variance:
    ``(1 + 2 sum_k (1 - k/n) phi^k) / n``."""
    k = np.arange(1, n)
    return (1.0 + 2.0 * np.sum((1.0 - k / n) * phi**k)) / n


def _ar1(phi: float, size: int, repeats: int, rng) -> np.ndarray:
    """``repeats`` stationary AR(1) series of unit variance, each of ``size`` samples."""
    e = rng.standard_normal((repeats, size)) * math.sqrt(1.0 - phi * phi)
    x0 = rng.standard_normal(repeats)
    return lfilter([1.0], [1.0, -phi], e, axis=1, zi=(phi * x0)[:, None])[0]


@pytest.mark.parametrize("phi", [0.0, 0.9])
def test_block_error_squared_has_the_expectation_of_batch_means(phi):
    """``E[SE^2] = (Var(block mean) - Var(mean)) / (B - 1)`` for a stationary series; for independent
    samples that is ``1 / N`` exactly, for an AR(1) of ``phi`` 0.9 (correlation time 19 samples) within
    3 % of the true variance of the mean with blocks of 1024 samples. Tolerance: 4 standard errors of the
    mean of 1600 independent estimates (5 % of it)."""
    rng = np.random.default_rng(12)
    size, blocks, repeats = 8192, 8, 1600
    x = _ar1(phi, size, repeats, rng)
    est = np.array([block_standard_error(s, blocks) ** 2 for s in x])
    expected = (_mean_variance(size // blocks, phi) - _mean_variance(size, phi)) / (blocks - 1)
    assert abs(est.mean() - expected) < 4 * est.std(ddof=1) / math.sqrt(repeats)
    assert expected == pytest.approx(_mean_variance(size, phi), rel=0.03)


def test_block_error_drops_the_earliest_samples_and_refuses_too_few():
    x = np.r_[1e6, np.arange(16.0)]  # the odd earliest sample is left out
    assert block_standard_error(x, 8) == pytest.approx(block_standard_error(np.arange(16.0), 8), rel=1e-15)
    assert math.isnan(block_standard_error(np.arange(15.0), 8))
    with pytest.raises(ValueError, match="blocks = 1"):
        block_standard_error(np.arange(16.0), 1)
