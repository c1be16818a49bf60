"""Checkpoints: everything a run needs to continue bit for bit, in one ``.npz`` file.

Contents are flat ``name -> array`` entries grouped by prefix (``fluid/``,
``forcing/``, ``autocorrelation/``, ``series/``, ``run/``); strings are stored
as 0-d unicode arrays, bytes as uint8 arrays. No pickles. Written atomically:
an interrupted write leaves the previous checkpoint in place.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .atomic import atomic_write

FORMAT_VERSION = 1


def _flatten(tree: dict, prefix: str = "") -> dict[str, np.ndarray]:
    out = {}
    for k, v in tree.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "/"))
        elif isinstance(v, bytes):
            out[key + "@bytes"] = np.frombuffer(v, dtype=np.uint8)
        else:
            out[key] = np.asarray(v)
    return out


def _unflatten(flat) -> dict:
    tree: dict = {}
    for key in flat.files:
        value = flat[key]
        name = key
        if key.endswith("@bytes"):
            name = key[: -len("@bytes")]
            value = value.tobytes()
        elif value.ndim == 0:
            value = value.item()
        parts = name.split("/")
        d = tree
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = value
    return tree


def save_checkpoint(path: str | Path, state: dict) -> None:
    """Write ``state`` (nested dicts of arrays, numbers, strings, bytes) atomically."""
    flat = _flatten({"format_version": FORMAT_VERSION, **state})
    with atomic_write(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **flat)


def load_checkpoint(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {path}")
    with np.load(path, allow_pickle=False) as flat:
        tree = _unflatten(flat)
    if tree.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"checkpoint {path}: format version {tree.get('format_version')} "
                         f"is not {FORMAT_VERSION}")
    return tree
