"""The two summary tables of ``docs/reproduction.md`` (the full-scale section) from a report's ``table.json``.

    python scripts/reproduction_tables.py docs/validation/reproduce-full/table.json

Prints markdown: the DPS clouds' averages against Table 3 and the theory, with the stochastic clouds'
``q_p^2`` and ``R_fp`` against DPS; then CSOP, the neighbour and the pair model against DPS per case
(the differences as the report's ``versus_dps_rows`` computes them).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from stocoll.report import versus_dps_rows

CASES = ("caseI", "caseII", "caseIII", "caseIV")
AGAINST = ("csop-lfa", "csop-gfa", "neighbour-lfa", "pairs-lfa")
COSTS = ("sop-lfa", "sop-gfa", "csop-lfa", "csop-gfa", "neighbour-lfa", "pairs-lfa")


def _row(name: str, cells) -> str:
    return f"| {name} | " + " | ".join(cells) + " |"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("table", help="a report's table.json")
    rows = json.loads(Path(ap.parse_args().table).read_text())
    at = {(r["case"], r["model"]): r for r in rows}
    vs = {(r["case"], r["model"]): r for r in versus_dps_rows(rows)}
    dps = [at[(c, "dps")] for c in CASES]
    out = ["| | I | II | III | IV |", "|---|---|---|---|---|",
           _row("`St_t` (DPS)", (f"{d['St_t']:.3g}" for d in dps)),
           _row("`R_fp` DPS (Table 3)", (f"{d['R_fp']:.3f} ({d['R_fp Table 3']:.2f})" for d in dps)),
           _row("`R_fp^coll` DPS (Table 3)", (f"{d['R_fp^coll']:.3f} ({d['R_fp^coll Table 3']:.2f})" for d in dps)),
           _row("`q_fp / (2 q_f@p^2)` DPS (Eq. 49)", (f"{d['q_fp/(2 q_f@p^2)']:.3f} ({d['Eq. 49']:.3f})" for d in dps)),
           _row("`q_p^2` DPS [m^2/s^2] (`q_fp/2`, Eq. 50)",
                (f"{d['q_p^2 [m^2/s^2]']:.4f} ({d['q_fp/2 (Eq. 50)']:.4f})" for d in dps))]
    for key, models in (("q_p^2 [m^2/s^2]", ("sop-lfa", "sop-gfa", *AGAINST)),
                        ("R_fp", ("sop-lfa", "csop-lfa", "csop-gfa", "neighbour-lfa", "pairs-lfa"))):
        short = key.split(" ")[0]
        out += [_row(f"`{short}` {m} against DPS", (vs[(c, m)][key] for c in CASES)) for m in models]
    out += [
        _row("`f_c` DPS [1/s] (Eq. 45; with CS `g0`)",
             (f"{d['f_c [1/s]']:.1f} ({d['Eq. 45 [1/s]']:.1f}; {d['Eq. 45 CS g0 [1/s]']:.1f})" for d in dps)),
        _row("DPS `n Gamma` [1/s] (kinetic kernel)", (f"{d['n Gamma [1/s]']:.1f}" for d in dps)),
        _row("DPS `g(d)`, `g_CS`, `g(d)/g_CS`",
             (f"{d['g(d)']:.2f}, {d['g_CS']:.2f}, {d['g(d) / g_CS']:.2f}" for d in dps)),
        _row("DPS `f_c / Eq. 45 g(d)`", (f"{d['f_c / Eq. 45 g(d)']:.3f}" for d in dps)),
        _row("DPS ghost `f` [1/s]", (f"{d['ghost f [1/s]']:.1f}" for d in dps)),
        _row("normalised `f_c` DPS (Eq. 55)", (f"{d['f_c normalised']:.3f} ({d['Eq. 55']:.3f})" for d in dps))]
    for label, key, fmt in (("`R_pp` colliding pairs", "R_pp coll", ".2f"), ("mean `\\|w\\|` [m/s]", "mean |w| [m/s]", ".3f"),
                            ("mean angle [rad]", "mean angle [rad]", ".3f")):
        out.append(_row(f"{label} DPS / CSOP-LFA / CSOP-GFA",
                        (" / ".join(format(at[(c, m)][key], fmt) for m in ("dps", "csop-lfa", "csop-gfa"))
                         for c in CASES)))
    out.append(_row("cost / DPS (SOP-LFA, SOP-GFA, CSOP-LFA, CSOP-GFA, neighbour, pairs)",
                    (", ".join(f"{at[(c, m)]['cost / DPS']:.2f}" for m in COSTS) for c in CASES)))
    out += ["", "| model | case | `q_p^2` | `R_fp` | `R_fp^coll` | `f_c` | `mean \\|w\\|` | `mean angle` | `R_pp coll` |",
            "|---|---|---|---|---|---|---|---|---|"]
    keys = ("q_p^2 [m^2/s^2]", "R_fp", "R_fp^coll", "f_c [1/s]", "mean |w| [m/s]", "mean angle [rad]", "R_pp coll")
    for m in AGAINST:
        for c in CASES:
            out.append(f"| {m} | {c[4:]} | " + " | ".join(vs[(c, m)][k] for k in keys) + " |")
    print("\n".join(out))


if __name__ == "__main__":
    main()
