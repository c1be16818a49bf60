"""Random streams.

The fluid forcing draws from one NumPy ``Philox`` stream (counter-based) per
purpose, seeded from the config; its full state is saved in checkpoints as
JSON. (Per-particle counter-based streams keyed by seed, stream, step and
particle id arrive with the particles.)
"""

from __future__ import annotations

import json

import numpy as np


def philox(seed: int) -> np.random.Generator:
    """A generator on a Philox counter-based bit generator."""
    return np.random.Generator(np.random.Philox(int(seed)))


def _encode(obj):
    if isinstance(obj, np.ndarray):
        return {"__ndarray__": obj.tolist(), "dtype": str(obj.dtype)}
    if isinstance(obj, dict):
        return {k: _encode(v) for k, v in obj.items()}
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def _decode(obj):
    if isinstance(obj, dict):
        if "__ndarray__" in obj:
            return np.array(obj["__ndarray__"], dtype=obj["dtype"])
        return {k: _decode(v) for k, v in obj.items()}
    return obj


def generator_state_to_json(gen: np.random.Generator) -> str:
    """The bit generator's full state as a JSON string."""
    return json.dumps(_encode(gen.bit_generator.state))


def generator_state_from_json(gen: np.random.Generator, text: str) -> None:
    """Restore a state saved by :func:`generator_state_to_json`."""
    gen.bit_generator.state = _decode(json.loads(text))
