"""Strict JSON files: NaN and infinities are written as ``null`` (bare ``NaN`` tokens are not JSON)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from .atomic import atomic_write


def strict(value: Any) -> Any:
    """``value`` with every non-finite float (nested in dicts, lists, tuples) replaced by ``None``."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict(v) for v in value]
    return value


def write_json(path: str | Path, value: Any, indent: int = 2) -> None:
    """Write ``value`` as strict JSON, atomically."""
    with atomic_write(path) as tmp:
        tmp.write_text(json.dumps(strict(value), indent=indent, default=float, allow_nan=False))
