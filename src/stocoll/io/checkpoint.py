"""Checkpoints: everything a run needs to continue bit for bit, in one ``.npz`` file.

Contents are flat ``name -> array`` entries grouped by prefix (``fluid/``,
``forcing/``, ``autocorrelation/``, ``series/``, ``run/``); strings are stored
as 0-d unicode arrays, bytes as uint8 arrays. No pickles. Written atomically:
an interrupted write leaves the previous checkpoint in place.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from .atomic import atomic_write

FORMAT_VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint that cannot be read (truncated, corrupt, or of another format)."""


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
    """The state written by :func:`save_checkpoint`, as nested dicts (0-d arrays as Python scalars, bytes restored).

    Raises ``FileNotFoundError`` when there is no file at ``path``, and
    ``stocoll.io.checkpoint.CheckpointError`` when it is truncated, corrupt or of another format version.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {path}")
    try:
        with np.load(path, allow_pickle=False) as flat:
            tree = _unflatten(flat)
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError) as err:
        raise CheckpointError(
            f"checkpoint {path} cannot be read ({type(err).__name__}: {err}): it is truncated or corrupt. stocoll "
            f"writes checkpoints atomically, so it was damaged afterwards (a copy, a full disk, another program); "
            f"restore it from a copy, or start the run again") from None
    if tree.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"checkpoint {path}: format version {tree.get('format_version')!r} "
                              f"is not {FORMAT_VERSION} (written by another version of stocoll)")
    return tree
