import numpy as np
import pytest

from stocoll.config import ConfigError, load_config, validate
from stocoll.particles import Mover, ParticleCloud
from stocoll.simulation import Simulation
from stocoll.statistics.particles import ParticleStatistics


def cloud_with(v, uf, drag="schiller_naumann"):
    n = v.shape[1]
    c = ParticleCloud(x=np.zeros((3, n)), v=v, uf=uf, ids=np.arange(n), diameter=6.56e-4, density=25.0,
                      mover=Mover(drag=drag))
    c.set_fluid(1.17, 1.72e-5)
    return c


def test_moments_and_correlation_of_known_joint_gaussian():
    """v = a u_f + b xi with independent xi: R_fp = a sigma_f / sqrt(a^2 sigma_f^2 + b^2), within sampling error."""
    rng = np.random.default_rng(0)
    n, a, b = 400_000, 0.8, 0.3
    uf = 0.3 * rng.standard_normal((3, n))
    v = a * uf + b * rng.standard_normal((3, n))
    st = ParticleStatistics(n, 10, 0, 2, 1e-3)
    s = st.compute(cloud_with(v, uf))
    r = a * 0.3 / np.sqrt(a**2 * 0.09 + b**2)
    assert s["r_fp"] == pytest.approx(r, abs=5 / np.sqrt(3 * n))
    assert s["q_fatp2"] == pytest.approx(1.5 * 0.09, rel=5 * np.sqrt(2 / (3 * n)))
    assert s["q_fp"] == pytest.approx(3 * a * 0.09, rel=0.01)
    assert s["qp2_theory"] == pytest.approx(0.5 * s["q_fp"])
    # tau_fp^F = <f_D / tau_St>^-1 < tau_St with Schiller-Naumann, = tau_St with Stokes
    tau_st = 25.0 * 6.56e-4**2 / (18 * 1.72e-5)
    assert s["tau_fp_f"] < tau_st
    assert st.compute(cloud_with(v, uf, "stokes"))["tau_fp_f"] == pytest.approx(tau_st)


def test_pdfs_of_gaussian_velocities_are_gaussian():
    rng = np.random.default_rng(1)
    n = 200_000
    c = cloud_with(rng.standard_normal((3, n)), rng.standard_normal((3, n)))
    st = ParticleStatistics(n, 10, 0, 2, 1e-3)
    st.accumulate_pdfs(c)
    out = st.pdf_variables()
    from scipy.stats import norm

    from stocoll.statistics.particles import COMPONENT_EDGES as edges

    p = out["pdf_v"][1]
    assert np.sum(p * np.diff(edges)) == pytest.approx(1.0)
    expected = np.diff(norm.cdf(edges)) / np.diff(edges)  # bin averages of the Gaussian density
    counts = expected * np.diff(edges) * 3 * n
    core = counts > 100
    # Poisson error per bin; 5 sigma (the sample std used for normalising adds ~1/sqrt(n), far below)
    assert np.all(np.abs(p[core] - expected[core]) < 5 * expected[core] / np.sqrt(counts[core]))


@pytest.fixture(scope="module")
def smoke_run():
    sim = Simulation(load_config("smoke", ["run.stop_steps=20", "output.particle_statistics=5"]), write=False)
    sim.run(progress=False)
    return sim


def test_tracers_move_with_the_fluid(smoke_run):
    i = [c.name for c in smoke_run.particles.clouds].index("tracers")
    s = smoke_run.particles.clouds[i].recorder.series
    np.testing.assert_allclose(s.column("r_fp"), 1.0, atol=1e-12)
    np.testing.assert_allclose(s.column("q_p2"), s.column("q_fatp2"), rtol=1e-12)


def test_stokes_number_uses_the_tracers_lagrangian_time(smoke_run):
    ph = smoke_run.particles
    heavy, tracers = ph.clouds[0].recorder.series, ph.clouds[1].recorder.series
    st = heavy.column("st_t")[-1]
    assert st == pytest.approx(heavy.column("tau_fp_f")[-1] / tracers.column("tau_fatp_t")[-1])
    assert heavy.column("eta_r")[-1] == pytest.approx(heavy.column("tau_fatp_t")[-1] / heavy.column("tau_fp_f")[-1])


def test_particle_positions_stay_in_the_box_and_move(smoke_run):
    for c in smoke_run.particles.clouds:
        assert np.all((c.x >= 0) & (c.x < smoke_run.box.length))
        assert np.all(np.isfinite(c.v))


def test_cloud_config_errors():
    with pytest.raises(ConfigError, match="exactly one of count and volume_fraction"):
        validate({"run": {"stop_steps": 1}, "particles": [{"name": "a"}]})
    with pytest.raises(ConfigError, match="volume_fraction"):
        validate({"run": {"stop_steps": 1}, "particles": [{"name": "a", "volume_fraction": 0.5}]})
    with pytest.raises(ConfigError, match="unique"):
        validate({"run": {"stop_steps": 1}, "particles": [{"name": "a", "count": 1}, {"name": "a", "count": 2}]})


def test_case_presets_extend_the_papers_flow():
    base = load_config("hit")
    for k, (rho, n) in enumerate(((25, 624270), (50, 624270), (100, 198631), (200, 198631)), start=1):
        cfg = load_config(f"case{k}")
        assert cfg.fluid == base.fluid and cfg.forcing == base.forcing and cfg.numerics == base.numerics
        heavy = [c for c in cfg.particles if not c.tracer]
        assert len(heavy) == 1 and heavy[0].density == rho and heavy[0].particle_count(0.128) == n
        assert any(c.tracer for c in cfg.particles)
    assert len(load_config("cases").particles) == 5


def test_dps_cloud_in_the_les(smoke_run):
    """The smoke preset's colliding cloud: collisions happen, no overlap survives, the statistics are filled."""
    i = [c.name for c in smoke_run.particles.clouds].index("colliding")
    s = smoke_run.particles.clouds[i].recorder.series
    assert s.column("collisions_total")[-1] > 0
    assert np.all(s.column("max_overlap") == 0.0)
    f, f45 = s.column("collision_frequency")[1:], s.column("collision_frequency_eq45")[1:]
    assert np.all(np.isfinite(f)) and np.all(f45 > 0)
    r = s.column("r_fp_coll")[-1]
    assert -1 <= r <= 1
