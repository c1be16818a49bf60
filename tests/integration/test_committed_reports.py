"""Every report committed under ``docs/validation/`` follows from the run outputs committed beside it."""

import json
from pathlib import Path

import pytest

from stocoll.report import SOURCES, rebuild_report

VALIDATION = Path(__file__).resolve().parents[2] / "docs" / "validation"
REPORTS = sorted(p.parent for p in VALIDATION.glob(f"*/{SOURCES}"))


def test_the_full_reproduction_is_among_the_rebuildable_reports():
    assert VALIDATION / "reproduce-full" in REPORTS


@pytest.mark.parametrize("folder", REPORTS, ids=[p.name for p in REPORTS])
def test_a_committed_report_rebuilds_to_its_table(folder, tmp_path):
    committed = json.loads((folder / "table.json").read_text())
    rebuild_report(folder, tmp_path)
    assert json.loads((tmp_path / "table.json").read_text()) == committed
