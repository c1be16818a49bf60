import pytest

from stocoll.config import (
    ConfigError,
    config_to_toml,
    describe_parameters,
    load_config,
    preset_names,
    validate,
)


def test_presets_are_valid():
    names = preset_names()
    assert {"hit", "smoke", "tgv"} <= set(names)
    for name in names:
        cfg = load_config(name)
        assert cfg.total_steps > 0


def test_hit_preset_is_the_papers_fluid():
    cfg = load_config("hit")
    assert cfg.box.length == 0.128 and cfg.numerics.grid_points == 64
    assert cfg.fluid.density == 1.17 and cfg.fluid.viscosity == 1.72e-5
    assert cfg.forcing.target_energy == 0.135 and cfg.sgs.constant == 0.12
    assert (cfg.forcing.kappa_min, cfg.forcing.kappa_max) == (170.0, 550.0)
    assert cfg.numerics.time_step == 6.75e-4


def test_bad_value_names_parameter_value_and_range():
    with pytest.raises(ConfigError) as err:
        load_config("smoke", ["fluid.viscosity=-1e-5"])
    msg = str(err.value)
    assert "fluid.viscosity" in msg and "-1e-05" in msg and ">= 0" in msg and "Pa s" in msg


def test_unknown_key_suggests_the_right_one():
    with pytest.raises(ConfigError, match="did you mean 'grid_points'"):
        load_config("smoke", ["numerics.grid_point=32"])


def test_all_problems_reported_at_once():
    with pytest.raises(ConfigError) as err:
        load_config("smoke", ["box.length=0", "sgs.constant=2", "numerics.scheme=\"RK5\""])
    msg = str(err.value)
    assert "3 problems" in msg and "box.length" in msg and "sgs.constant" in msg and "RK5" in msg


def test_inverted_band_and_missing_stop_are_errors():
    with pytest.raises(ConfigError, match="kappa_max"):
        load_config("hit", ["forcing.kappa_min=600"])
    with pytest.raises(ConfigError, match="no stop criterion"):
        validate({"run": {}})


def test_odd_grid_and_unknown_preset():
    with pytest.raises(ConfigError, match="even"):
        load_config("smoke", ["numerics.grid_points=17"])
    with pytest.raises(ConfigError, match="did you mean 'smoke'"):
        load_config("smok")


def test_resolved_toml_round_trips(tmp_path):
    cfg = load_config("hit", ["run.stop_time=0.1", "output.statistics={every_time = 0.01}"])
    p = tmp_path / "c.toml"
    p.write_text(config_to_toml(cfg))
    again = load_config(p)
    assert again == cfg
    assert again.output.statistics.interval(cfg.numerics.time_step) == 15


def test_schedule_shorthand_and_due():
    cfg = load_config("smoke", ["output.statistics=5"])
    s = cfg.output.statistics
    assert [n for n in range(12) if s.due(n, 1.0)] == [0, 5, 10]


def test_every_parameter_documents_unit_and_description():
    lines = describe_parameters().splitlines()
    assert len(lines) > 30
    for line in lines:
        assert "[" in line and ": " in line


def test_stochastic_cloud_settings_and_their_errors():
    cfg = load_config("smoke", ["particles.0.collisions=csop", "particles.0.stochastic.frequency=gfa",
                                "particles.0.stochastic.zaichik_z=flow", "particles.0.stochastic.r_fp=0.8"])
    s = cfg.particles[0].stochastic
    assert (s.frequency, s.zaichik_z, s.r_fp, s.q_p2) == ("gfa", "flow", 0.8, "online")
    with pytest.raises(ConfigError, match=r"stochastic\.r_fp = 1\.5: must be a number in \(-1, 1\) or 'online'"):
        load_config("smoke", ["particles.0.collisions=csop", "particles.0.stochastic.r_fp=1.5"])
    with pytest.raises(ConfigError, match="frequency"):
        load_config("smoke", ["particles.0.stochastic.frequency=lfaa"])
    with pytest.raises(ConfigError, match="tracers do not collide"):
        load_config("smoke", ["particles.1.collisions=sop"])
    with pytest.raises(ConfigError, match="lagrangian_time"):
        load_config("smoke", ["particles.0.stochastic.lagrangian_time=-1"])


def test_demo_is_the_default_run_with_a_dps_and_a_csop_cloud():
    from stocoll.cli import DEFAULT_PRESET

    cfg = load_config(DEFAULT_PRESET)
    assert [c.collisions for c in cfg.particles] == ["dps", "csop"]
    a, b = cfg.particles
    assert (a.diameter, a.density, a.count) == (b.diameter, b.density, b.count)  # the same particles
    assert b.stochastic.start_step == 100  # the paper's hold-off


def test_coupling_and_gravity_are_checked_before_any_work():
    """Tracers cannot act on the fluid; two-way clouds of different collision models in one flow are refused
    (they would not be separate experiments); gravity must be finite."""
    smoke = load_config("smoke")
    names = [c.name for c in smoke.particles]
    tracer = next(i for i, c in enumerate(smoke.particles) if c.tracer)
    with pytest.raises(ConfigError, match="tracers have no mass to act on the fluid"):
        load_config("smoke", [f"particles.{tracer}.coupling='two-way'"])
    models = {c.collisions: i for i, c in enumerate(smoke.particles) if not c.tracer}
    assert len(models) >= 2, names
    two = [f"particles.{i}.coupling='two-way'" for i in list(models.values())[:2]]
    with pytest.raises(ConfigError, match="use different collision models"):
        load_config("smoke", two)
    cfg = load_config("smoke", two[:1] + ["fluid.gravity=[0, 0, -9.81]"])
    assert cfg.fluid.gravity == (0.0, 0.0, -9.81)
    with pytest.raises(ConfigError, match="fluid.gravity"):
        load_config("smoke", ["fluid.gravity=[0, 0, 1e9]"])
