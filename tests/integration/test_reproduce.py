"""`stocoll reproduce --scale smoke` and `stocoll report` end to end: every figure and table is produced."""

import json
import math
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from stocoll.cli import main
from stocoll.report import FIGURES, rebuild_report
from stocoll.simulation import _cpu_name

DATA = Path(__file__).resolve().parents[1] / "data"
#: the processor that wrote tests/data/smoke_table_before.json
SMOKE_TABLE_PROCESSOR = "Intel(R) Xeon(R) Processor"
#: on another processor the same code gives other last bits (the libraries pick their vector code for the
#: processor: FFTW's plans, NumPy's loops; which of them differs was not checked): on an AMD EPYC, at most
#: 9.2e-15 relative (R_fp^coll), with the code of 2026-12-16 and of 2026-12-17 alike (their tables there are
#: identical to the last bit); ten times that is allowed on other processors
ROUND_OFF_ACROSS_PROCESSORS = 1e-13


def _differences(got: list[dict], want: list[dict], rel: float) -> list[str]:
    """The entries of two tables (rows of dicts) that differ: floats by more than ``rel`` relative, anything
    else at all."""
    out = []
    for i, (g, w) in enumerate(zip(got, want)):
        for k, v in w.items():
            a = g.get(k)
            same = (math.isclose(a, v, rel_tol=rel, abs_tol=0.0) if isinstance(a, float) and isinstance(v, float)
                    else a == v)
            if not same:
                out.append(f"row {i} ({w.get('case')}, {w.get('model')}) {k}: {a!r} against {v!r}")
    return out + ([f"{len(got)} rows against {len(want)}"] if len(got) != len(want) else [])


def test_smoke_reproduction_writes_every_figure_and_table(tmp_path):
    out = tmp_path / "repro"
    r = CliRunner().invoke(main, ["reproduce", "--scale", "smoke", "--output", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    report = out / "report" / "report.md"
    text = report.read_text()
    for name in FIGURES:
        png = out / "report" / f"{name}.png"
        assert png.exists() and png.stat().st_size > 5000, name
        assert f"({name}.png)" in text
    rows = json.loads((out / "report" / "table.json").read_text())
    assert {(r["case"], r["model"]) for r in rows} == {
        (c, m) for c in ("caseI", "caseII", "caseIII", "caseIV")
        for m in ("dps", "sop-lfa", "sop-gfa", "csop-lfa", "csop-gfa")}
    # every number the same as before the cloud objects and registries, bit for bit (wall-time ratios aside;
    # columns added since are not in the committed file) on the kind of processor that wrote the file
    before = json.loads((DATA / "smoke_table_before.json").read_text())
    got = [{k: r[k] for k in b if k != "cost / DPS"} for r, b in zip(rows, before)]
    want = [{k: v for k, v in b.items() if k != "cost / DPS"} for b in before]
    if _cpu_name() == SMOKE_TABLE_PROCESSOR:
        assert got == want
    else:
        assert _differences(got, want, ROUND_OFF_ACROSS_PROCESSORS) == []
    dps = [r for r in rows if r["model"] == "dps"]
    assert all(r["g(d)"] is None or r["g(d)"] >= 0 for r in dps) and "ghost f [1/s]" in dps[0]
    assert "R_fp Table 3" in text and "## Wall time" in text and "## Configuration" in text
    # the collision part of the wall time: DPS contact search and resolution, a part of the cloud's time
    clouds = json.loads((out / "summary.json").read_text())["particles"]
    for name, a in clouds.items():
        assert ("contact_seconds" in a) == name.endswith("-dps"), name
        if name.endswith("-dps"):
            assert 0 < a["contact_seconds"] < a["wall_seconds"], name
    assert "of which DPS collisions" in text
    # the same report as one self-contained page: every figure embedded, no file it links to
    page = (out / "report" / "report.html").read_text()
    assert page.count('src="data:image/png;base64,') == len(FIGURES) and ".png\"" not in page
    assert "<table>" in page and "R_fp Table 3" in page
    # the report is rebuilt from the saved output alone
    (out / "report" / "report.md").unlink()
    r = CliRunner().invoke(main, ["report", str(out)])
    assert r.exit_code == 0 and report.exists(), r.output
    # reproduce on the same directory resumes from its checkpoint (here: already finished) and reports again
    r = CliRunner().invoke(main, ["reproduce", "--scale", "smoke", "--output", str(out), "--no-progress"])
    assert r.exit_code == 0 and "report:" in r.output, r.output


def test_report_of_a_run_that_is_not_a_reproduction_is_a_clear_error(tmp_path):
    (tmp_path / "config.toml").write_text('extends = "smoke"\n')
    r = CliRunner().invoke(main, ["report", str(tmp_path)])
    assert r.exit_code != 0 and "stocoll reproduce" in r.output


def test_unknown_case_is_a_clear_error(tmp_path):
    r = CliRunner().invoke(main, ["reproduce", "--scale", "smoke", "--cases", "I,V", "--output", str(tmp_path / "x")])
    assert r.exit_code != 0 and "must be among I, II, III, IV" in r.output


def test_a_reproduction_run_in_parts_joins_one_report(tmp_path):
    """Cases run separately compute the same flow (one-way coupling, seeded forcing): one report takes both."""
    parts = []
    for case in ("I", "III"):
        out = tmp_path / f"case{case}"
        r = CliRunner().invoke(main, ["reproduce", "--scale", "smoke", "--cases", case, "--output", str(out),
                                      "--no-progress"])
        assert r.exit_code == 0, r.output
        parts.append(out)
    joined = tmp_path / "joined"
    r = CliRunner().invoke(main, ["report", *map(str, parts), "--output", str(joined)])
    assert r.exit_code == 0, r.output
    rows = json.loads((joined / "table.json").read_text())
    assert {r["case"] for r in rows} == {"caseI", "caseIII"} and len(rows) == 10
    text = (joined / "report.md").read_text()
    assert "identical to the last bit" in text  # the two runs' q_f^2(t) agree bitwise
    assert "All 2 runs together" in text and text.count("## Configuration of") == 2
    for name in FIGURES:
        assert (joined / f"{name}.png").exists(), name
    # the report names its runs relative to itself: moved together with them, it rebuilds to the same table
    moved = tmp_path / "moved"
    moved.mkdir()
    for d in (*parts, joined):
        shutil.copytree(d, moved / d.name, ignore=shutil.ignore_patterns("checkpoint*"))
    assert json.loads((moved / "joined" / "sources.json").read_text())["runs"] == ["../caseI", "../caseIII"]
    rebuild_report(moved / "joined", tmp_path / "rebuilt")
    assert (tmp_path / "rebuilt" / "table.json").read_text() == (joined / "table.json").read_text()
    # a joined report needs its own folder; a run given twice, a case in two runs, runs of different flows
    # or of different lengths are refused with the reason
    r = CliRunner().invoke(main, ["report", *map(str, parts)])
    assert r.exit_code != 0 and "--output" in r.output
    r = CliRunner().invoke(main, ["report", str(parts[0]), str(parts[0]), "--output", str(joined)])
    assert r.exit_code != 0 and "given twice" in r.output
    copy = tmp_path / "copy"
    shutil.copytree(parts[0], copy)
    r = CliRunner().invoke(main, ["report", str(parts[0]), str(parts[1]), str(copy), "--output", str(joined)])
    assert r.exit_code != 0 and "both hold clouds of caseI" in r.output
    summary = json.loads((copy / "summary.json").read_text())
    (copy / "summary.json").write_text(json.dumps({**summary, "final_step": summary["final_step"] - 1}))
    r = CliRunner().invoke(main, ["report", str(parts[1]), str(copy), "--output", str(joined)])
    assert r.exit_code != 0 and "ended at step" in r.output
    cfg = parts[1] / "config.toml"
    cfg.write_text(cfg.read_text().replace("seed = 1\n", "seed = 2\n", 1))
    r = CliRunner().invoke(main, ["report", *map(str, parts), "--output", str(joined)])
    assert r.exit_code != 0 and "ran different flows: [forcing] seed = 1 vs 2" in r.output


def test_two_way_reproduction_runs_each_model_in_its_own_flow(tmp_path):
    """--coupling two-way: one run per model of case I, each cloud two-way coupled in a flow of its own (the
    flows part as the clouds act on them), one report of them all; a second call finds them done."""
    import numpy as np
    import xarray as xr

    from stocoll.config import load_config

    out = tmp_path / "r2w"
    r = CliRunner().invoke(main, ["reproduce", "--scale", "smoke", "--cases", "I", "--coupling", "two-way",
                                  "--output", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    runs = sorted(p for p in out.iterdir() if p.name.startswith("caseI-"))
    assert [p.name for p in runs] == sorted(f"caseI-{m}" for m in ("dps", "sop-lfa", "sop-gfa", "csop-lfa",
                                                                   "csop-gfa"))
    q = {}
    for p in runs:
        cfg = load_config(p / "config.toml")
        assert [c.coupling for c in cfg.particles if not c.tracer] == ["two-way"]
        with xr.open_dataset(p / "statistics.nc", engine="h5netcdf") as ds:
            q[p.name] = ds["q_f2"].values
    assert not np.array_equal(q["caseI-dps"], q["caseI-csop-gfa"])  # each cloud changed its own flow
    report = (out / "report" / "report.md").read_text()
    assert "two-way coupled and come from 5 runs" in report and "caseI | csop-gfa" in report
    # a run whose summary says it was interrupted is not taken as done: mark one so, and it runs again
    summary = out / "caseI-dps" / "summary.json"
    marked = json.loads(summary.read_text())
    marked["interrupted"] = "SIGTERM"
    summary.write_text(json.dumps(marked))
    done = (out / "caseI-sop-lfa" / "summary.json").stat().st_mtime_ns
    again = CliRunner().invoke(main, ["reproduce", "--scale", "smoke", "--cases", "I", "--coupling", "two-way",
                                      "--output", str(out), "--no-progress"])
    assert again.exit_code == 0, again.output
    assert json.loads(summary.read_text())["interrupted"] is None  # rerun from its checkpoint to the end
    assert (out / "caseI-sop-lfa" / "summary.json").stat().st_mtime_ns == done  # finished runs are skipped


def test_the_calibrated_flows_change_the_forcing_only():
    """``--flow calibrated`` runs the cases on the ``hit-calibrated`` forcing, ``--flow table3`` on
    ``hit-table3``'s (between it and ``hit``); every other setting is the reproduction's, and an unknown
    flow is refused by name."""
    import pytest

    from stocoll.config import load_config
    from stocoll.config.loading import config_to_dict
    from stocoll.reproduction import build_config

    paper = build_config("full")
    calibrated = build_config("full", flow="calibrated")
    preset = config_to_dict(load_config("hit-calibrated"))["forcing"]
    assert calibrated["forcing"] == preset and preset != paper["forcing"]
    assert preset["correlation_time"] == 0.208 and preset["spectrum_exponent"] == -5.0
    same = {k for k in paper if k not in ("forcing", "name", "description")}
    assert all(calibrated[k] == paper[k] for k in same)
    assert calibrated["name"] == "reproduce-full-calibrated"
    table3 = build_config("full", flow="table3")
    between = config_to_dict(load_config("hit-table3"))["forcing"]
    assert table3["forcing"] == between and between["correlation_time"] == 0.208
    assert preset["spectrum_exponent"] < between["spectrum_exponent"] < paper["forcing"]["spectrum_exponent"]
    assert all(table3[k] == paper[k] for k in same)
    with pytest.raises(ValueError, match="flow 'wavy': must be one of paper, calibrated, table3"):
        build_config("full", flow="wavy")
    r = CliRunner().invoke(main, ["reproduce", "--flow", "wavy"])
    assert r.exit_code != 0 and "'wavy' is not one of 'paper', 'calibrated', 'table3'" in r.output


def test_the_real_partner_variants_join_a_reproduction_when_asked_for():
    """``--models all`` adds the variants' clouds to every case, each a valid config (the neighbour-LFA and
    pairs-LFA clouds with the local n_p in every case: their partners are local); the paper's five stay the
    default; an unknown model is refused by name."""
    from stocoll.config import load_config
    from stocoll.reproduction import ALL_MODELS, MODELS, build_config, split_name

    assert not {"neighbour-lfa", "pairs-lfa"} & set(MODELS) and {"neighbour-lfa", "pairs-lfa"} <= set(ALL_MODELS)
    cfg = load_config(build_config("full", ("I", "II", "III", "IV"), ALL_MODELS))  # every cloud name valid
    clouds = {c.name: c for c in cfg.particles}
    assert {split_name(name)[1] for name in clouds if split_name(name)} == set(ALL_MODELS)
    for case in ("caseI", "caseIV"):
        for model, kind in (("neighbour-lfa", "neighbour"), ("pairs-lfa", "pairs")):
            c = clouds[f"{case}-{model}"]
            assert c.collisions == kind and c.stochastic.number_density == "local"
            assert c.stochastic.start_step == 100 and split_name(c.name) == (case, model)
    for case in ("caseI", "caseIV"):  # the pairs with Enskog's factor: the same but g0
        c, plain = clouds[f"{case}-pairs-lfa-cs"], clouds[f"{case}-pairs-lfa"]
        assert c.stochastic.g0 == "carnahan_starling" and plain.stochastic.g0 == "one"
        assert c.model_copy(update={"name": plain.name, "stochastic": plain.stochastic}) == plain
        assert c.stochastic.model_copy(update={"g0": "one"}) == plain.stochastic
    assert clouds["caseIV-csop-lfa"].stochastic.number_density == "global"  # the paper's, unchanged
    with pytest.raises(ValueError, match="must be among dps, sop-lfa, sop-gfa, csop-lfa, csop-gfa, neighbour-lfa, "
                                         "pairs-lfa"):
        build_config("full", ("I",), ("dps", "nsop"))
    r = CliRunner().invoke(main, ["reproduce", "--scale", "smoke", "--models", "dps,nsop"])
    assert r.exit_code != 0 and "models ['nsop']" in r.output


def test_variants_from_another_run_of_the_flow_join_the_report(tmp_path):
    """The variants beyond the paper may be run apart from the paper's models of their case (same flow): the
    report takes both, says whose cost ratio is across runs, and refuses a cloud given by two runs."""
    runs = {}
    for name, models in (("paper", "dps,csop-lfa"), ("variants", "neighbour-lfa,pairs-lfa")):
        runs[name] = tmp_path / name
        r = CliRunner().invoke(main, ["reproduce", "--scale", "smoke", "--cases", "I", "--models", models,
                                      "--output", str(runs[name]), "--no-progress"])
        assert r.exit_code == 0, r.output
    joined = tmp_path / "joined"
    r = CliRunner().invoke(main, ["report", str(runs["paper"]), str(runs["variants"]), "--output", str(joined)])
    assert r.exit_code == 0, r.output
    rows = json.loads((joined / "table.json").read_text())
    assert {r["model"] for r in rows} == {"dps", "csop-lfa", "neighbour-lfa", "pairs-lfa"}
    text = (joined / "report.md").read_text()
    assert "`cost / DPS` of `caseI-neighbour-lfa`, `caseI-pairs-lfa` is against the DPS cloud of another run" in text
    copy = tmp_path / "copy"
    shutil.copytree(runs["variants"], copy)
    r = CliRunner().invoke(main, ["report", str(runs["paper"]), str(runs["variants"]), str(copy),
                                  "--output", str(joined)])
    assert r.exit_code != 0 and "both hold the neighbour-lfa cloud of caseI" in r.output
