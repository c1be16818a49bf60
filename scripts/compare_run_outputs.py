"""Whether a rerun wrote the same numbers as another run of the same configuration, to the last bit.

    python scripts/compare_run_outputs.py RUN_A RUN_B [--partial]

Reads every ``*.nc`` file of ``RUN_A`` (``statistics.nc``, ``particles_*.nc``) and the same file of
``RUN_B``, and compares each numeric variable. Prints the number compared, the number identical and, for each
that differs, its largest difference relative to ``RUN_B``'s largest magnitude. Exit status 1 if any differs.

``--partial``: ``RUN_A`` stopped early (interrupted at a checkpoint, say). Only the time series are
compared (variables along a time dimension: ``time``, ``spectrum_time``), over the samples ``RUN_A`` holds;
the accumulated ones (PDFs, averages, autocorrelations over their lags) are left out, since they cover
different times.
"""

from __future__ import annotations

import argparse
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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_a", type=Path)
    ap.add_argument("run_b", type=Path)
    ap.add_argument("--partial", action="store_true", help="RUN_A stopped early: compare the time series it holds")
    args = ap.parse_args()
    compared, identical, differ = compare(args.run_a, args.run_b, args.partial)
    what = "time series over the samples of RUN_A" if args.partial else "variables"
    print(f"{compared} {what} compared, {identical} identical to the last bit")
    for f, name, rel in differ:
        print(f"  differs: {f}:{name}  largest difference {rel:.3g} of the largest magnitude")
    return 1 if differ or compared == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
