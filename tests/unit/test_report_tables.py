"""The report's comparison of each stochastic cloud with the DPS cloud of its case."""

import math

from stocoll.report import VERSUS_DPS, versus_dps_rows


def test_relative_difference_from_the_dps_cloud_of_the_same_case():
    rows = [
        {"case": "caseI", "model": "dps", "q_p^2 [m^2/s^2]": 0.08, "R_fp": 0.8, "f_c [1/s]": 100.0},
        {"case": "caseI", "model": "sop-lfa", "q_p^2 [m^2/s^2]": 0.06, "R_fp": 0.84, "f_c [1/s]": math.nan,
         "cost / DPS": 0.4},
        {"case": "caseII", "model": "dps", "q_p^2 [m^2/s^2]": 0.05},
        {"case": "caseII", "model": "csop-gfa", "q_p^2 [m^2/s^2]": 0.05},
        {"case": "caseIII", "model": "csop-lfa", "q_p^2 [m^2/s^2]": 0.04},  # no DPS cloud: no comparison
    ]
    out = versus_dps_rows(rows)
    assert [(r["case"], r["model"]) for r in out] == [("caseI", "sop-lfa"), ("caseII", "csop-gfa")]
    first = out[0]
    assert first["q_p^2 [m^2/s^2]"] == "-25.0 %" and first["R_fp"] == "+5.0 %"
    assert first["f_c [1/s]"] == "–" and first["R_fp^coll"] == "–"  # missing or not finite: no number
    assert first["cost / DPS"] == 0.4 and set(VERSUS_DPS) <= set(first)
    assert out[1]["q_p^2 [m^2/s^2]"] == "+0.0 %"


def test_costs_timed_apart_from_their_dps_cloud_name_the_machines():
    """A cloud timed in another run than its case's DPS cloud: on the same processor the report says the two
    were not timed together; on another it names both processors and the tracers' wall time in each run."""
    from stocoll.report import _apart_costs

    def part(d, processor, tracers):
        return {"dir": d, "machine": {"processor": processor},
                "summary": {"particles": {"tracers": {"wall_seconds": tracers}}}}

    run = {"parts": [part("main", "CPU A", 12.0), part("same", "CPU A", 11.0), part("other", "CPU B", 30.0)]}
    owners = {"caseI-dps": "main", "caseI-pairs-lfa": "same", "caseI-csop-fluid-acc-lfa": "other"}
    md = "\n".join(_apart_costs(run, ["caseI-csop-fluid-acc-lfa", "caseI-pairs-lfa"], owners))
    same, other = [line for line in md.split("\n") if line]
    assert "`caseI-pairs-lfa`" in same and "same processor" in same and "csop-fluid" not in same
    assert "`caseI-csop-fluid-acc-lfa`" in other and "`CPU B`, the DPS cloud's `CPU A`" in other
    assert "30.0 s in `other` and 12.0 s in `main`" in other
