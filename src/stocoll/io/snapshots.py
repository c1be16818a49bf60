"""Velocity-field snapshots as CF-style netCDF (opens in xarray and ParaView)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .atomic import atomic_write


def write_velocity_snapshot(path: str | Path, velocity: np.ndarray, x: np.ndarray, time: float, step: int,
                            attrs: dict) -> None:
    """Write ``velocity`` (3, N, N, N) [m/s] on coordinates ``x`` [m] atomically."""
    import xarray as xr

    coords = {d: (d, x, {"units": "m", "axis": d.upper()}) for d in ("x", "y", "z")}
    ds = xr.Dataset(
        {name: (("x", "y", "z"), velocity[i], {"units": "m/s", "long_name": f"fluid velocity, {name[-1]} component"})
         for i, name in enumerate(("u_x", "u_y", "u_z"))},
        coords=coords,
        attrs={**attrs, "time": float(time), "step": int(step)},
    )
    with atomic_write(path) as tmp:
        ds.to_netcdf(tmp, engine="h5netcdf")
