"""Run directories: a new run never writes into another run's directory.

A run claims its directory before any work: a new one (unique default
names, created atomically), or one that is empty. A non-empty directory is
refused with what to do instead (resume it, choose another, or
``overwrite``, which moves the old run aside, never deletes it).
"""

from __future__ import annotations

import logging
import os
from datetime import datetime, timezone
from pathlib import Path

log = logging.getLogger("stocoll")


class RunDirectoryError(ValueError):
    """A run directory that cannot be used (the message says why and what to do)."""


def _stamp() -> str:
    return datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S")


def default_run_directory(parent: str | Path, name: str) -> Path:
    """``<parent>/<name>-<UTC time>``, with ``-2``, ``-3``, ... if that exists: created here, so two runs started
    in the same second never share one."""
    parent = Path(parent)
    _make_parent(parent)
    stamp = _stamp()
    for k in range(1, 10_000):
        path = parent / (f"{name}-{stamp}" if k == 1 else f"{name}-{stamp}-{k}")
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue
        except OSError as err:
            raise RunDirectoryError(f"cannot create a run directory in {parent}: {err.strerror or err}") from None
    raise RunDirectoryError(f"no free run directory name for {name!r} in {parent}")  # pragma: no cover


def claim_run_directory(path: str | Path, overwrite: bool = False) -> Path:
    """Make ``path`` the directory of a new run: created if missing; refused if it holds anything, unless
    ``overwrite``, which renames the old directory to ``<path>.replaced-<UTC time>`` first."""
    path = Path(path)
    try:
        return _claim(path, overwrite)
    except OSError as err:
        raise RunDirectoryError(f"cannot use {path} as a run directory: {err.strerror or err}") from None


def _claim(path: Path, overwrite: bool) -> Path:
    if path.exists() and not path.is_dir():
        raise RunDirectoryError(f"run directory {path} is a file, not a directory; choose another --output")
    if path.is_dir() and any(path.iterdir()):
        what = "a run" if (path / "config.toml").exists() else "files"
        if not overwrite:
            hint = f", continue it with: stocoll run --resume {path}" if (path / "checkpoint.npz").exists() else ""
            raise RunDirectoryError(
                f"run directory {path} is not empty (it holds {what}); a new run never writes over another: "
                f"choose another --output{hint}, or pass --overwrite to move the old one aside")
        aside = path.with_name(f"{path.name}.replaced-{_stamp()}")
        k = 2
        while aside.exists():
            aside = path.with_name(f"{path.name}.replaced-{_stamp()}-{k}")
            k += 1
        os.replace(path, aside)
        log.warning("--overwrite: the old contents of %s moved to %s", path, aside)
    _make_parent(path.parent)
    path.mkdir(exist_ok=True)
    return path


def _make_parent(parent: Path) -> None:
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        bad = next((p for p in [parent, *parent.parents] if p.exists() and not p.is_dir()), parent)
        raise RunDirectoryError(f"cannot create a run directory under {parent}: {bad} is a file") from None
    except PermissionError as err:
        raise RunDirectoryError(f"cannot create a run directory under {parent}: {err.strerror}") from None
