"""`stocoll reproduce --scale smoke` and `stocoll report` end to end: every figure and table is produced."""

import json

from click.testing import CliRunner

from stocoll.cli import main
from stocoll.report import FIGURES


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
    assert "R_fp Table 3" in text and "## Wall time" in text and "## Configuration" in text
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
