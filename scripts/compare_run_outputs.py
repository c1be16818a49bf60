"""Whether a rerun wrote the same numbers as another run of the same configuration, to the last bit.

    python scripts/compare_run_outputs.py RUN_A RUN_B [--partial]
    python scripts/compare_run_outputs.py REPORT_A/table.json REPORT_B/table.json

Reads every ``*.nc`` file of ``RUN_A`` (``statistics.nc``, ``particles_*.nc``) and the same file of
``RUN_B``, and compares each numeric variable. Prints the number compared, the number identical and, for each
that differs, its largest difference relative to ``RUN_B``'s largest magnitude. Exit status 1 if any differs.

``--partial``: ``RUN_A`` stopped early (interrupted at a checkpoint, say). Only the time series are
compared (variables along a time dimension: ``time``, ``spectrum_time``), over the samples ``RUN_A`` holds;
the accumulated ones (PDFs, averages, autocorrelations over their lags) are left out, since they cover
different times.

Two report tables (``table.json`` of ``stocoll report``): every value of every row (a case and a model),
compared as the JSON holds it. Prints the number of values compared and identical and, for each column that
differs, the rows where it does, ``A -> B``. Exit status 1 if any differs.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import h5py
import numpy as np


def _numeric_variables(h: h5py.File) -> list[str]:
    """The paths of a file's numeric variables."""
    names: list[str] = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "fiu":
            names.append(name)

    h.visititems(visit)
    return names


def _along_time(ds: h5py.Dataset) -> bool:
    """Whether the variable's first dimension is a time axis (or the variable is one)."""
    if ds.ndim == 0:
        return False
    scales = list(ds.dims[0].values())
    first = scales[0].name if scales else ds.name
    return first.rsplit("/", 1)[-1].endswith("time")


def compare(run_a: Path, run_b: Path, partial: bool) -> tuple[int, int, list[tuple[str, str, float]]]:
    """(compared, identical, [(file, variable, relative difference)]) for the two runs' output files."""
    compared = identical = 0
    differ: list[tuple[str, str, float]] = []
    files = sorted(run_a.glob("*.nc"))
    if not files:
        raise SystemExit(f"{run_a}: no *.nc output files")
    for fa in files:
        fb = run_b / fa.name
        if not fb.exists():
            raise SystemExit(f"{fb}: missing (it is in {run_a})")
        with h5py.File(fa, "r") as ha, h5py.File(fb, "r") as hb:
            for name in _numeric_variables(ha):
                a = ha[name][()]
                if name not in hb:
                    differ.append((fa.name, name, float("inf")))
                    continue
                b = hb[name][()]
                if partial:
                    if not _along_time(ha[name]) or a.shape[1:] != b.shape[1:] or a.shape[0] > b.shape[0]:
                        continue
                    b = b[: a.shape[0]]
                compared += 1
                if a.shape == b.shape and np.array_equal(a, b, equal_nan=True):
                    identical += 1
                    continue
                if a.shape != b.shape:
                    differ.append((fa.name, f"{name} {a.shape} against {b.shape}", float("inf")))
                    continue
                finite = np.isfinite(b) & np.isfinite(a)
                scale = float(np.abs(b[finite]).max()) if finite.any() else 0.0
                diff = float(np.abs(a[finite].astype(float) - b[finite].astype(float)).max()) if finite.any() else 0.0
                if not np.array_equal(np.isnan(a), np.isnan(b)):
                    diff = float("inf")  # a value against a NaN
                differ.append((fa.name, name, diff / scale if scale else diff))
    return compared, identical, differ


def compare_tables(table_a: Path, table_b: Path) -> tuple[int, int, dict[str, list[str]]]:
    """(compared, identical, {column: ["case model: A -> B", ...]}) for two report tables, row by row."""
    rows_a, rows_b = (json.loads(t.read_text()) for t in (table_a, table_b))
    key = [(r["case"], r["model"]) for r in rows_a]
    if key != [(r["case"], r["model"]) for r in rows_b]:
        raise SystemExit(f"{table_a} and {table_b} hold other rows (cases and models)")
    compared = identical = 0
    differ: dict[str, list[str]] = {}
    for ra, rb in zip(rows_a, rows_b):
        for column in sorted(set(ra) | set(rb)):
            a, b = ra.get(column), rb.get(column)
            compared += 1
            both_nan = isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)
            if a == b or both_nan:
                identical += 1
            else:
                differ.setdefault(column, []).append(f"{ra['case']} {ra['model']}: {a!r} -> {b!r}")
    return compared, identical, differ


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_a", type=Path, help="a run directory, or a report's table.json")
    ap.add_argument("run_b", type=Path, help="the same of the other run or report")
    ap.add_argument("--partial", action="store_true", help="RUN_A stopped early: compare the time series it holds")
    args = ap.parse_args()
    if args.run_a.suffix == ".json":
        compared, identical, columns = compare_tables(args.run_a, args.run_b)
        print(f"{compared} values of {args.run_a.name} compared, {identical} identical")
        for column, rows in columns.items():
            print(f"  differs: {column!r} in {len(rows)} rows")
            for row in rows:
                print(f"    {row}")
        return 1 if columns or compared == 0 else 0
    compared, identical, differ = compare(args.run_a, args.run_b, args.partial)
    what = "time series over the samples of RUN_A" if args.partial else "variables"
    print(f"{compared} {what} compared, {identical} identical to the last bit")
    for f, name, rel in differ:
        print(f"  differs: {f}:{name}  largest difference {rel:.3g} of the largest magnitude")
    return 1 if differ or compared == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
