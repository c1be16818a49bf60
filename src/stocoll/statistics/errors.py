"""Sampling errors of time averages from a run's time series (batch means)."""

from __future__ import annotations

import math

import numpy as np


def block_standard_error(x, blocks: int = 8) -> float:
    """The standard error of the mean of a correlated series ``x`` (1-D) from ``blocks`` consecutive block
    means (batch means): ``std(block means, ddof=1) / sqrt(blocks)``.

    The blocks end at the last sample; the first ``len(x) % blocks`` samples, the earliest of a series that
    starts at the averaging time, are left out. The estimate holds when a block is several correlation
    times long; it has ``blocks - 1`` degrees of freedom, so its relative scatter is about
    ``1 / sqrt(2 (blocks - 1))``. NaN when a block would hold fewer than two samples.
    """
    if blocks < 2:
        raise ValueError(f"blocks = {blocks}: at least 2 block means are needed for a spread")
    x = np.asarray(x, dtype=float).ravel()
    n = x.size // blocks
    if n < 2:
        return math.nan
    means = x[x.size - n * blocks:].reshape(blocks, n).mean(axis=1)
    return float(means.std(ddof=1) / math.sqrt(blocks))
