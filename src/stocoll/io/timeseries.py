"""Time series of statistics, kept in memory and written as self-describing netCDF.

The file holds one dimension per sampling schedule (``time`` for scalars,
``spectrum_time`` x ``kappa`` for spectra, ``lag`` for the autocorrelation),
units and long names on every variable, and the resolved config, package
version and creation details as global attributes. It is rewritten whole and
atomically on every flush (it is small), so it is never half-written and a
resumed run rewrites exactly what an uninterrupted one would.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .atomic import atomic_write


class TimeSeries:
    """Records of scalars and spectra.

    Parameters
    ----------
    variables : dict
        ``name -> (units, long_name)`` of the scalars recorded.
    """

    def __init__(self, variables: dict[str, tuple[str, str]]):
        self.variables = dict(variables)
        self.step: list[int] = []
        self.time: list[float] = []
        self.values: dict[str, list[float]] = {k: [] for k in variables}
        self.spectrum_step: list[int] = []
        self.spectrum_time: list[float] = []
        self.spectra: list[np.ndarray] = []

    def append(self, step: int, time: float, values: dict[str, float]) -> None:
        """Record the scalars of fluid step ``step`` at ``time`` [s]; ``values`` maps variable names to numbers
        (a variable missing from it is recorded as NaN).
        """
        self.step.append(int(step))
        self.time.append(float(time))
        for k in self.variables:
            self.values[k].append(float(values.get(k, np.nan)))

    def append_spectrum(self, step: int, time: float, spectrum: np.ndarray) -> None:
        """Record a copy of an energy spectrum [m^3/s^2] of step ``step`` at ``time`` [s], one value per
        wavenumber shell.
        """
        self.spectrum_step.append(int(step))
        self.spectrum_time.append(float(time))
        self.spectra.append(np.asarray(spectrum, dtype=float).copy())

    def column(self, name: str) -> np.ndarray:
        """The recorded values of the variable ``name``, one per :meth:`append`, as an array."""
        return np.asarray(self.values[name])

    # ------------------------------------------------------------ state
    def state(self) -> dict[str, np.ndarray]:
        """Checkpoint state (a dict of arrays): steps, times and each variable's values (``v_<name>``); the
        spectra's steps, times and values (one row per sample).
        """
        d = {"step": np.asarray(self.step, dtype=np.int64), "time": np.asarray(self.time)}
        for k, v in self.values.items():
            d[f"v_{k}"] = np.asarray(v)
        d["spectrum_step"] = np.asarray(self.spectrum_step, dtype=np.int64)
        d["spectrum_time"] = np.asarray(self.spectrum_time)
        d["spectra"] = np.asarray(self.spectra) if self.spectra else np.zeros((0, 0))
        return d

    def load_state(self, d) -> None:
        """Restore the checkpoint state of :meth:`state`; a variable the checkpoint does not hold is NaN at the
        samples recorded before.
        """
        self.step = [int(x) for x in d["step"]]
        self.time = [float(x) for x in d["time"]]
        for k in self.variables:  # a variable the checkpoint's run did not record: missing (NaN) until now
            saved = d.get(f"v_{k}")
            self.values[k] = [float(x) for x in saved] if saved is not None else [float("nan")] * len(self.step)
        self.spectrum_step = [int(x) for x in d["spectrum_step"]]
        self.spectrum_time = [float(x) for x in d["spectrum_time"]]
        self.spectra = [np.asarray(x) for x in d["spectra"]] if len(d["spectrum_step"]) else []

    # ------------------------------------------------------------ output
    def to_dataset(self, kappa: np.ndarray | None, attrs: dict, extra: dict | None = None):
        """An ``xarray.Dataset`` of everything recorded (spectra only when ``kappa`` is given).

        ``extra`` maps variable names to ``(dims, data, attrs)``.
        """
        import xarray as xr

        coords = {
            "time": ("time", np.asarray(self.time), {"units": "s", "long_name": "simulated time"}),
            "step": ("time", np.asarray(self.step, dtype=np.int64), {"long_name": "fluid time step index"}),
        }
        if kappa is not None:
            coords["kappa"] = ("kappa", np.asarray(kappa), {"units": "1/m", "long_name": "wavenumber shell centre"})
            coords["spectrum_time"] = ("spectrum_time", np.asarray(self.spectrum_time),
                                       {"units": "s", "long_name": "simulated time of the spectra"})
        ds = xr.Dataset(coords=coords, attrs=attrs)
        for k, (units, long_name) in self.variables.items():
            ds[k] = ("time", np.asarray(self.values[k]), {"units": units, "long_name": long_name})
        if kappa is not None:
            spectra = np.asarray(self.spectra) if self.spectra else np.zeros((0, len(kappa)))
            ds["energy_spectrum"] = (("spectrum_time", "kappa"), spectra,
                                     {"units": "m^3/s^2", "long_name": "energy spectrum E(kappa), shells of width kappa0"})
        for name, (dims, data, a) in (extra or {}).items():
            crd = {d: ds.coords[d] for d in dims if d in ds.coords}
            ds[name] = xr.DataArray(data, dims=dims, coords=crd, attrs=a)
        return ds

    def write(self, path: str | Path, kappa: np.ndarray | None, attrs: dict, extra: dict | None = None) -> None:
        """Write everything recorded to the netCDF file ``path``, atomically (the arguments of :meth:`to_dataset`)."""
        ds = self.to_dataset(kappa, attrs, extra)
        with atomic_write(path) as tmp:
            ds.to_netcdf(tmp, engine="h5netcdf")


def open_statistics(path: str | Path):
    """Open a statistics file (or a run directory) as an ``xarray.Dataset``, loaded into memory."""
    import xarray as xr

    path = Path(path)
    if path.is_dir():
        path = path / "statistics.nc"
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()
