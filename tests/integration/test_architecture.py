"""The architecture's promises: components by registry, physics free of output, one-way imports."""

import shutil
import subprocess

import numpy as np
import pytest
import xarray as xr

from stocoll.collisions import COLLISION_MODELS, CollisionModel, CollisionRecords
from stocoll.config import ConfigError, config_to_dict, load_config, validate
from stocoll.simulation import Simulation


class CountingCollisions(CollisionModel):
    """A test model: the particles move as without collisions, and each sub-step records one synthetic
    collision of the first two particles (head-on along x), counted in an output variable."""

    participants = 2
    output_variables = {"model_calls": ("1", "sub-steps this model has run")}

    def __init__(self):
        self.calls = 0

    @classmethod
    def from_config(cls, cloud_config):
        return cls()

    def advance(self, cloud, ctx):
        records = []
        for _ in range(ctx.substeps):
            cloud.mover.advance(cloud, ctx, substeps=1)
            self.calls += 1
            k = np.array([[1.0], [0.0], [0.0]])
            records.append(CollisionRecords(cloud.v[:, :1].copy(), cloud.v[:, 1:2].copy(), k, cloud.uf[:, :1].copy(),
                                            cloud.uf[:, 1:2].copy(), 1, ctx.time))
        return records

    def inputs(self):
        return {"model_calls": float(self.calls)}

    def state(self):
        return {"calls": self.calls}

    def load_state(self, d):
        self.calls = int(d["calls"])


@pytest.fixture
def counting_model():
    COLLISION_MODELS.register("counting", CountingCollisions)
    yield CountingCollisions
    COLLISION_MODELS.unregister("counting")


def test_a_collision_model_registered_from_a_test_runs_end_to_end(counting_model, tmp_path):
    cfg = load_config("smoke", ["run.stop_steps=8", "output.particle_statistics=4", "output.checkpoint=4"])
    cfg.particles[0].collisions = "counting"  # validated through the registry
    sim = Simulation(cfg, run_dir=tmp_path / "run")
    sim.run(progress=False)
    cloud = sim.particles[cfg.particles[0].name]
    assert isinstance(cloud.collisions, counting_model) and cloud.collisions.calls == 8 * 10
    ds = xr.load_dataset(tmp_path / "run" / f"particles_{cloud.name}.nc", engine="h5netcdf")
    assert ds.attrs["collisions"] == "counting"
    assert list(ds["model_calls"].values) == [0.0, 40.0, 80.0]  # steps 0, 4, 8
    assert ds["collisions_total"].values[-1] == 8 * 10
    # f_c = 2 particles per collision x 10 per step / (N x 4 steps x dt)
    n, dt = cloud.count, cfg.numerics.time_step
    assert ds["collision_frequency"].values[-1] == pytest.approx(2 * 40 / (n * 4 * dt))
    # the model's state goes through the checkpoint: the run resumed from its last one has the same count
    shutil.copytree(tmp_path / "run", tmp_path / "again")
    r = Simulation.resume(tmp_path / "again")
    assert r.fluid.step_index == 8 and r.particles[cloud.name].collisions.calls == 80


def test_an_unregistered_name_is_refused_with_the_choices():
    d = config_to_dict(load_config("smoke"))
    d["particles"][0]["collisions"] = "DPS"
    with pytest.raises(ConfigError, match=r"particles\.0\.collisions = 'DPS': unknown collision model \(did you mean "
                                          r"'dps'\?\); allowed: 'none', 'dps', 'sop', 'csop'"):
        validate(d)


def test_output_settings_do_not_change_the_particles():
    """Two runs that differ only in what they write and when: the same particles, bit for bit (the stochastic
    models' fluid time scales come from their own schedule, not from the output's statistics)."""
    base = ["run.stop_steps=16"]
    other = base + ["output.statistics=3", "output.spectra=5", "output.autocorrelation=2",
                    "output.autocorrelation_window=0.01", "output.particle_statistics=5",
                    "output.particle_autocorrelation=3", "output.pdf_start_time=0.004", "output.progress=0"]
    states = []
    for overrides in (base, other):
        sim = Simulation(load_config("smoke", overrides), write=False)
        sim.run(progress=False)
        states.append({c.name: (c.x.copy(), c.v.copy(), c.collisions.inputs()) for c in sim.particles})
        assert sim.timescales is not None
    assert (states[0].keys() == states[1].keys())
    for name in states[0]:
        a, b = states[0][name], states[1][name]
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]), name
        assert a[2] == b[2] or all(x == y or (x != x and y != y) for x, y in zip(a[2].values(), b[2].values())), name


def test_import_layers_hold():
    """The import contract of pyproject.toml (import-linter): physics imports no output, layers run one way."""
    lint = shutil.which("lint-imports")
    assert lint is not None, "import-linter is part of the test extra"
    r = subprocess.run([lint], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 broken" in r.stdout


def test_components_passed_directly_are_the_same_as_their_config():
    """A cloud built in Python (mover, CSOP model) runs bit for bit as the same cloud from the TOML config, and
    the objects print what they are."""
    from stocoll.collisions import CSOP
    from stocoll.particles import Mover, make_cloud

    d = config_to_dict(load_config("smoke"))
    d["particles"] = [c for c in d["particles"] if c["name"] == "csop"]
    from_config = Simulation(validate(d), write=False)
    from_config.run(progress=False)
    model = CSOP(frequency="lfa", start_step=4, covariance="project", seed=3, stream="csop")
    cloud = make_cloud(1500, 0.128, 3e-3, 100.0, seed=3, name="csop", mover=Mover(), collisions=model)
    cloud.set_fluid(1.17, 1.72e-5)
    d["particles"] = []
    direct = Simulation(validate(d), write=False, clouds=[cloud])
    direct.run(progress=False)
    a, b = from_config.particles["csop"], direct.particles["csop"]
    assert np.array_equal(a.x, b.x) and np.array_equal(a.v, b.v)
    assert a.recorder.series.column("collisions_total")[-1] == b.recorder.series.column("collisions_total")[-1] > 0
    text = repr(direct)
    assert "csop: 1500 x d_p = 0.003 m" in text and "CSOP-LFA (local n_p)" in text
    assert repr(cloud).startswith("ParticleCloud('csop': 1500 x d_p = 0.003 m")
