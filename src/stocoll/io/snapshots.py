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


def write_particle_snapshot(path: str | Path, cloud, time: float, step: int, attrs: dict) -> None:
    """Positions [m], velocities and fluid velocity seen [m/s] and ids of a cloud, one row per particle."""
    import xarray as xr

    order = np.argsort(cloud.ids, kind="stable")  # by id, whatever the current cell sort
    data = {"id": (("particle",), cloud.ids[order], {"long_name": "particle identity"})}
    for i, ax in enumerate("xyz"):
        data[ax] = (("particle",), cloud.x[i, order], {"units": "m", "long_name": f"position {ax}"})
        data[f"v_{ax}"] = (("particle",), cloud.v[i, order], {"units": "m/s", "long_name": f"particle velocity {ax}"})
        data[f"uf_{ax}"] = (("particle",), cloud.uf[i, order],
                            {"units": "m/s", "long_name": f"fluid velocity seen {ax}"})
    ds = xr.Dataset(data, attrs={**attrs, "time": float(time), "step": int(step), "cloud": cloud.name})
    with atomic_write(path) as tmp:
        ds.to_netcdf(tmp, engine="h5netcdf")
