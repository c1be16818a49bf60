"""Two reproductions' tables side by side: Table 3, Eq. 49 and the collision rate, per case, before and after.

    python scripts/compare_reproductions.py BEFORE/table.json AFTER/table.json [--names paper-flow calibrated]

Prints markdown: the DPS clouds against Table 3 and the theory, the parts of the DPS collision rate, and the
stochastic clouds against their DPS cloud, each cell ``before -> after``.
"""

from __future__ import annotations

import argparse
import json
import math

CASES = ("caseI", "caseII", "caseIII", "caseIV")
DPS_KEYS = [("R_fp", "R_fp Table 3"), ("R_fp^coll", "R_fp^coll Table 3"), ("q_fp/(2 q_f@p^2)", "Eq. 49"),
            ("q_p^2 [m^2/s^2]", None), ("St_t", None), ("f_c [1/s]", "Eq. 45 [1/s]"), ("g(d)", "g_CS"),
            ("f_c / Eq. 45 g(d)", None)]
VERSUS = ("q_p^2 [m^2/s^2]", "R_fp", "R_fp^coll", "f_c [1/s]", "mean |w| [m/s]", "mean angle [rad]", "R_pp coll")


def _num(v) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def _f(v, digits=3) -> str:
    return f"{v:.{digits}g}" if _num(v) else "–"


def _rows(path):
    rows = json.loads(open(path).read())
    out = {(r["case"], r["model"]): dict(r) for r in rows}
    for r in out.values():  # the derived columns, for tables written before they were
        if not _num(r.get("g_CS")) and _num(r.get("Eq. 45 CS g0 [1/s]")) and _num(r.get("Eq. 45 [1/s]")):
            r["g_CS"] = r["Eq. 45 CS g0 [1/s]"] / r["Eq. 45 [1/s]"]
        if not _num(r.get("f_c / Eq. 45 g(d)")) and _num(r.get("Eq. 45 g(d) [1/s]")):
            r["f_c / Eq. 45 g(d)"] = r["f_c [1/s]"] / r["Eq. 45 g(d) [1/s]"]
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--names", nargs=2, default=("before", "after"))
    a = ap.parse_args(argv)
    b, c = _rows(a.before), _rows(a.after)
    cases = [k for k in CASES if (k, "dps") in b and (k, "dps") in c]
    print(f"DPS, {a.names[0]} -> {a.names[1]} (reference in brackets):\n")
    print("| | " + " | ".join(cases) + " |")
    print("|---" * (len(cases) + 1) + "|")
    for key, ref in DPS_KEYS:
        cells = []
        for k in cases:
            x, y = b[(k, "dps")].get(key), c[(k, "dps")].get(key)
            r = c[(k, "dps")].get(ref) if ref else None
            cells.append(f"{_f(x)} -> {_f(y)}" + (f" ({_f(r)})" if _num(r) else ""))
        print(f"| `{key}`" + (f" (`{ref}`)" if ref else "") + " | " + " | ".join(cells) + " |")
    print(f"\nStochastic clouds against DPS, {a.names[0]} -> {a.names[1]} [%]:\n")
    print("| case | model | " + " | ".join("`" + k.replace("|", "\\|") + "`" for k in VERSUS) + " |")  # a table cell
    print("|---|---" + "|---" * len(VERSUS) + "|")
    for k in cases:
        for model in ("sop-lfa", "sop-gfa", "csop-lfa", "csop-gfa"):
            if (k, model) not in b or (k, model) not in c:
                continue
            cells = []
            for key in VERSUS:
                d = []
                for t in (b, c):
                    x, ref = t[(k, model)].get(key), t[(k, "dps")].get(key)
                    d.append(f"{100 * (x - ref) / abs(ref):+.1f}" if _num(x) and _num(ref) and ref else "–")
                cells.append(" -> ".join(d))
            print(f"| {k} | {model} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
