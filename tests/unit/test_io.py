import numpy as np
import pytest
import xarray as xr

from stocoll.io import TimeSeries, atomic_write, load_checkpoint, save_checkpoint


def test_checkpoint_round_trip(tmp_path):
    state = {"fluid": {"c": np.arange(6, dtype=complex).reshape(2, 3), "time": 1.5, "step": 7},
             "run": {"config": "name = 'x'", "wisdom": b"\x00\x01abc"}}
    p = tmp_path / "ck.npz"
    save_checkpoint(p, state)
    back = load_checkpoint(p)
    np.testing.assert_array_equal(back["fluid"]["c"], state["fluid"]["c"])
    assert back["fluid"]["time"] == 1.5 and back["fluid"]["step"] == 7
    assert back["run"]["config"] == "name = 'x'" and back["run"]["wisdom"] == b"\x00\x01abc"


def test_missing_checkpoint_is_clear(tmp_path):
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        load_checkpoint(tmp_path / "none.npz")


def test_atomic_write_keeps_old_file_on_failure(tmp_path):
    p = tmp_path / "f.txt"
    p.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_write(p) as tmp:
            tmp.write_text("half")
            raise RuntimeError("crash")
    assert p.read_text() == "old"
    assert list(tmp_path.iterdir()) == [p]


def test_timeseries_is_self_describing(tmp_path):
    ts = TimeSeries({"q_f2": ("m^2/s^2", "kinetic energy")})
    for i in range(3):
        ts.append(i, 0.1 * i, {"q_f2": 1.0 + i})
    ts.append_spectrum(0, 0.0, np.ones(4))
    p = tmp_path / "s.nc"
    ts.write(p, np.arange(4.0), {"title": "t"})
    ds = xr.open_dataset(p, engine="h5netcdf")
    assert ds["q_f2"].dims == ("time",) and ds["q_f2"].attrs["units"] == "m^2/s^2"
    assert ds["energy_spectrum"].dims == ("spectrum_time", "kappa")
    np.testing.assert_array_equal(ds["step"].values, [0, 1, 2])
    ds.close()
    back = TimeSeries({"q_f2": ("m^2/s^2", "kinetic energy")})
    back.load_state(ts.state())
    assert back.values == ts.values and back.spectrum_step == [0]
