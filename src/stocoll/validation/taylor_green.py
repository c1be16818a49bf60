"""Taylor–Green problems: the exact 2-D decaying mode and the 3-D Re = 1600 vortex.

The 3-D reference is the 512^3 pseudo-spectral DNS of the International
Workshop on High-Order CFD Methods, case C3.5 (time, kinetic energy,
dissipation rate, enstrophy, in units of L/V0 with the box ``[0, 2 pi L)^3``).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..config import SimulationConfig, load_config

REFERENCE_FILE = "tgv_re1600/spectral_Re1600_512.gdiag"


def taylor_green_2d_exact(c0: np.ndarray, viscosity: float, wavenumber: float, t: float) -> np.ndarray:
    """Coefficients of the decaying 2-D Taylor–Green mode at time ``t``: ``c0 exp(-2 nu k^2 t)``."""
    return c0 * np.exp(-2.0 * viscosity * wavenumber**2 * t)


def reference_dir() -> Path | None:
    """Folder holding the reference data.

    Looked for in order: ``$STOCOLL_REFERENCE``; ``shared/reference`` beside
    (or above) the source tree; the copy under ``tests/data`` of the source
    tree (a byte-for-byte copy, with its provenance in its README).
    """
    env = os.environ.get("STOCOLL_REFERENCE")
    candidates = [Path(env)] if env else []
    here = Path(__file__).resolve()
    for parent in here.parents:
        candidates.append(parent / "shared" / "reference")
        candidates.append(parent.parent / "shared" / "reference")
    candidates += [parent / "tests" / "data" for parent in here.parents]
    for c in candidates:
        if (c / REFERENCE_FILE).is_file():
            return c
    return None


def load_tgv_reference(path: str | Path | None = None) -> dict[str, np.ndarray]:
    """The 512^3 reference history: ``t``, ``energy``, ``dissipation``, ``enstrophy`` (arrays)."""
    if path is None:
        d = reference_dir()
        if d is None:
            raise FileNotFoundError("Taylor-Green reference data not found: set STOCOLL_REFERENCE to the folder "
                                    f"holding {REFERENCE_FILE}")
        path = d / REFERENCE_FILE
    data = np.loadtxt(path)
    return {"t": data[:, 0], "energy": data[:, 1], "dissipation": data[:, 2], "enstrophy": data[:, 3]}


def tgv_config(grid_points: int = 64, stop_time: float = 20.0, time_step: float | None = None,
               statistics_every: int = 10, **overrides) -> SimulationConfig:
    """The ``tgv`` preset at another resolution or length (DNS, Re = 1600, L = 2 pi, V0 = 1)."""
    dt = time_step if time_step is not None else 0.01 * 64 / grid_points
    items = [f"numerics.grid_points={grid_points}", f"numerics.time_step={dt}", f"run.stop_time={stop_time}",
             f"output.statistics={statistics_every}", "numerics.fft_planner=\"estimate\""]
    items += [f"{k}={v!r}" if isinstance(v, str) else f"{k}={v}" for k, v in overrides.items()]
    return load_config("tgv", [i.replace("'", '"') for i in items])
