"""``stocoll report RUN_DIR...``: the paper's figures and Table 3 rebuilt from a reproduction's saved output.

Reads only the run directory (``config.toml``, ``run.json``, ``summary.json``,
``statistics.nc``, ``particles_<cloud>.nc`` and, if present, the cost sweep
``cost_sweep.json`` of ``benchmarks/cost_sweep.py``; another sweep file can be
named with ``sweep``) and writes
``RUN_DIR/report/report.md`` with its PNG figures beside it, the same as one
self-contained ``report.html`` (figures embedded) and the tables as ``table.json``. Several run
directories of one flow (a reproduction run in parts) join one report
(:func:`load_runs` checks that they computed the same flow). Clouds are
recognised by the names of :mod:`stocoll.reproduction` (``caseI-dps``,
``caseII-csop-lfa``, ...); other clouds are ignored.

Figures (analogues of the paper's): 2 velocity PDFs against the Gaussian;
4 impact points on the collision plane; 6 cost per iteration against the
particle count (from the sweep); 7 ``q_fp / (2 q_f@p^2)`` against ``eta_r`` with
Eq. 49; 8 slip PDFs of colliding particles, real and fictitious; 9 ``q_p^2``
over time per model; 10 ``R_pp`` against ``St_t`` with Eqs. 17, 51, 53; 11 and
12 PDFs of ``|w|`` and of the collision angle; 13 the normalised collision
frequency against ``eta_r`` with Eq. 55 (and the frequency beside Eq. 45).
Each has the paper's stated values and the theory drawn on it.
"""

from __future__ import annotations

import json
import math
import numbers
from pathlib import Path

import numpy as np

from .collisions import correlation
from .config.changes import EXECUTION_ONLY
from .reproduction import ALL_MODELS, CASES, MODELS, REAL_PARTNER_VARIANTS, VARIANTS, split_name

__all__ = ["write_report", "rebuild_report", "load_run", "load_runs"]

SOURCES = "sources.json"  # beside a report: the run directories (and sweep) it was built from

#: the paper's Table 3 (LES-DPS): R_fp and R_fp of colliding particles
TABLE3 = {"caseI": (0.82, 0.77), "caseII": (0.74, 0.69), "caseIII": (0.61, 0.56), "caseIV": (0.46, 0.42)}
#: St_t of the paper's cases (caseI stated, the others from shared/paper/cases.md)
PAPER_ST = {"caseI": 0.79, "caseII": 1.5, "caseIII": 2.9, "caseIV": 5.8}
#: the model every other is read against: the paper's LES-DPS (deterministic hard spheres)
REFERENCE = "dps"
LABEL = {"dps": "LES-DPS", "sop-lfa": "SOP-LFA", "sop-gfa": "SOP-GFA", "csop-lfa": "CSOP-LFA", "csop-gfa": "CSOP-GFA",
         "neighbour-lfa": "neighbour-LFA", "pairs-lfa": "pairs-LFA", "pairs-lfa-cs": "pairs-LFA, CS g0",
         "pairs-lfa-cs-sub2": "pairs-LFA, CS g0, subcells 2", "pairs-lfa-cs-push": "pairs-LFA, CS g0, lists per push",
         "pairs-lfa-cs-nearest": "pairs-LFA, CS g0, nearest in turn",
         "pairs-lfa-cs-closest": "pairs-LFA, CS g0, closest first",
         "pairs-lfa-cs-nearest-dt5": "pairs-LFA, CS g0, nearest in turn, every 5th push",
         "csop-acceleration-lfa": "CSOP-LFA on u_f and a_f", "csop-fluid-acc-lfa": "CSOP-LFA on u_f and Du/Dt",
         "csop-fluid-acc-corr-lfa": "CSOP-LFA on u_f and Du/Dt, correlated residual"}
#: model -> (colour, line style, marker); LFA and GFA of one model in two shades, so markers tell them apart
STYLE = {"dps": ("k", "-", "o"), "sop-lfa": ("tab:blue", "--", "s"), "sop-gfa": ("tab:cyan", ":", "D"),
         "csop-lfa": ("tab:red", "--", "^"), "csop-gfa": ("tab:orange", ":", "v"),
         "neighbour-lfa": ("tab:green", "-.", "P"), "pairs-lfa": ("tab:purple", "-.", "X"),
         "pairs-lfa-cs": ("tab:pink", "-.", "*"),
         "pairs-lfa-cs-sub2": ("tab:olive", "-.", "h"), "pairs-lfa-cs-push": ("tab:brown", "-.", "p"),
         "pairs-lfa-cs-nearest": ("tab:green", ":", "8"),
         "pairs-lfa-cs-closest": ("tab:red", ":", "H"),
         "pairs-lfa-cs-nearest-dt5": ("tab:purple", ":", "1"),
         "csop-acceleration-lfa": ("tab:gray", "--", "<"), "csop-fluid-acc-lfa": ("tab:cyan", "-.", ">"),
         "csop-fluid-acc-corr-lfa": ("tab:blue", "-.", "d")}
CASE_MARK = {"caseI": "o", "caseII": "s", "caseIII": "^", "caseIV": "D"}
FIGURES = ("fig02_velocity_pdfs", "fig04_impact_points", "fig06_cost", "fig07_qfp", "fig08_slip", "fig09_qp2",
           "fig10_rpp", "fig11_relative_velocity", "fig12_collision_angle", "fig13_frequency", "pair_statistics")


def load_run(run_dir: Path, sweep: Path | None = None) -> dict:
    """Everything the report needs from one run directory."""
    return load_runs([run_dir], sweep)


#: config sections that must agree for clouds of different runs to have seen the same flow
FLOW_SECTIONS = ("box", "fluid", "sgs", "forcing", "initial", "numerics")


def _load_part(run_dir: Path) -> dict:
    import xarray as xr

    from .config import load_config

    if not (run_dir / "config.toml").exists():
        raise FileNotFoundError(f"{run_dir}: no config.toml; not a run directory")
    cfg = load_config(run_dir / "config.toml")
    clouds = {}
    for cc in cfg.particles:
        key = split_name(cc.name)
        f = run_dir / f"particles_{cc.name}.nc"
        if key is not None and f.exists():
            clouds[key] = xr.load_dataset(f, engine="h5netcdf")
    if not clouds:
        raise ValueError(f"{run_dir}: no clouds of a reproduction (names like 'caseI-dps'); run "
                         "'stocoll reproduce' first")
    stats = run_dir / "statistics.nc"
    q_f2 = None
    if stats.exists():
        with xr.open_dataset(stats, engine="h5netcdf") as ds:
            if "q_f2" in ds:
                q_f2 = (ds.time.values.copy(), ds.q_f2.values.copy())
    read = lambda name: json.loads((run_dir / name).read_text()) if (run_dir / name).exists() else {}  # noqa: E731
    return {"dir": run_dir, "config": cfg, "clouds": clouds, "summary": read("summary.json"),
            "machine": read("run.json"), "q_f2": q_f2}


def _check_same_flow(a: dict, b: dict) -> None:
    """Clouds of two runs may share a report only if both runs computed the same flow over the same times
    (two-way runs: the same flow settings and times; each run's flow is its cloud's own)."""
    ca, cb = a["config"], b["config"]
    for sec in FLOW_SECTIONS:
        skip = EXECUTION_ONLY.get(sec, ())
        da, db = getattr(ca, sec).model_dump(), getattr(cb, sec).model_dump()
        diff = sorted(k for k in da if k not in skip and da[k] != db.get(k))
        if diff:
            raise ValueError(f"{a['dir']} and {b['dir']} ran different flows: [{sec}] {diff[0]} = "
                             f"{da[diff[0]]!r} vs {db[diff[0]]!r}; a report joins only runs of one flow")
    for key in ("averages_start_time", "pdf_start_time"):
        va, vb = getattr(ca.output, key), getattr(cb.output, key)
        if va != vb:
            raise ValueError(f"{a['dir']} and {b['dir']}: output.{key} = {va} vs {vb}; their averages "
                             "would cover different times")
    ea, eb = a["summary"].get("final_step"), b["summary"].get("final_step")
    if ea != eb:
        raise ValueError(f"{a['dir']} ended at step {ea} and {b['dir']} at step {eb}; a report joins runs "
                         "that ran to the same time (resume the shorter with 'stocoll reproduce --output DIR')")


def _two_way(cfg) -> bool:
    """Whether the run's collision clouds are two-way coupled (each one's flow is its own)."""
    clouds = [c for c in cfg.particles if not c.tracer]
    return bool(clouds) and all(c.coupling == "two-way" for c in clouds)


def _flow_difference(parts: list[dict]) -> tuple[str, float | None]:
    """How the resolved energy q_f^2(t) of the runs compares: ('identical' | 'differs' | why not compared, the
    largest relative difference)."""
    missing = [str(p["dir"]) for p in parts if p["q_f2"] is None]
    if missing:
        return f"not compared: no q_f^2 in {', '.join(missing)}/statistics.nc", None
    t0, q0 = parts[0]["q_f2"]
    worst, same = 0.0, True
    for p in parts[1:]:
        t, q = p["q_f2"]
        if t.shape != t0.shape or not np.array_equal(t, t0):
            return f"not compared: {p['dir']} wrote q_f^2 at other times than {parts[0]['dir']}", None
        same = same and np.array_equal(q, q0, equal_nan=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.abs(q - q0) / np.abs(q0)
        if np.isnan(rel).any() and not np.array_equal(np.isnan(q), np.isnan(q0)):
            return f"differs: q_f^2 is NaN in one run and not in the other ({p['dir']})", math.inf
        worst = max(worst, float(np.nanmax(rel)) if np.isfinite(rel).any() else 0.0)
    return ("identical", 0.0) if same else ("differs", worst)


def load_runs(run_dirs, sweep: Path | None = None) -> dict:
    """Everything the report needs from one run directory or several runs of the same flow.

    A reproduction may be run in parts (``--cases I,II`` then ``--cases III,IV``):
    one-way coupling and a seeded flow make each part compute the same flow, so
    their clouds share one report. A two-way reproduction (``stocoll reproduce
    --coupling two-way``) runs every cloud in a flow of its own: its runs join one
    report with the same settings and times, each case's models from several runs. The runs must agree on every flow setting
    (the sections of ``FLOW_SECTIONS``: ``box``, ``fluid``, ``sgs``, ``forcing``, ``initial``, ``numerics``;
    less the execution settings of ``stocoll.config.changes.EXECUTION_ONLY``), the averaging times
    and the last step, hold disjoint clouds, and each case's clouds must come
    from one run (its cost ratios are then measured in one run); the report
    states how the runs' ``q_f^2(t)`` compare."""
    dirs = [Path(d) for d in run_dirs]
    if not dirs:
        raise ValueError("no run directory given")
    seen = [d.resolve() for d in dirs]
    twice = next((d for i, d in enumerate(dirs) if seen[i] in seen[:i]), None)
    if twice is not None:
        raise ValueError(f"{twice} is given twice")
    parts = [_load_part(d) for d in dirs]
    two_way = all(_two_way(p["config"]) for p in parts)
    if any(_two_way(p["config"]) for p in parts) and not two_way:
        raise ValueError("a report joins either one-way runs of one flow or two-way runs, not both")
    if len(parts) > 1:
        for p in parts:
            if not p["summary"]:
                raise ValueError(f"{p['dir']}: no summary.json (the run did not finish); finish it with "
                                 "'stocoll reproduce --output DIR' before joining it to a report")
        for other in parts[1:]:
            _check_same_flow(parts[0], other)
    case_owner: dict[str, Path] = {}
    for p in parts if not two_way else ():  # two-way: every model of a case in its own run, by design
        # the paper's models of a case from one run (their cost ratios measured together); the variants
        # beyond the paper may come from another run of the same flow
        for case in sorted({c for c, m in p["clouds"] if m in MODELS}):
            prev = case_owner.setdefault(case, p["dir"])
            if prev != p["dir"]:
                raise ValueError(f"{prev} and {p['dir']} both hold clouds of {case}; a report takes the paper's "
                                 "models of each case from one run")
    seen_clouds: dict[tuple, Path] = {}
    for p in parts:
        for key in p["clouds"]:
            prev = seen_clouds.setdefault(key, p["dir"])
            if prev != p["dir"]:
                raise ValueError(f"{prev} and {p['dir']} both hold the {key[1]} cloud of {key[0]}")
    clouds = {k: v for p in parts for k, v in p["clouds"].items()}
    if sweep is not None:
        sweep_file = Path(sweep)
    else:
        sweep_file = next((d / "cost_sweep.json" for d in dirs if (d / "cost_sweep.json").exists()),
                          dirs[0] / "cost_sweep.json")
    cfg = parts[0]["config"]
    start = cfg.output.averages_start_time
    versions = sorted({str(p["machine"].get("stocoll", "?")) for p in parts})
    return {"dir": dirs[0], "dirs": dirs, "parts": parts, "config": cfg, "clouds": clouds,
            "summary": parts[0]["summary"], "machine": parts[0]["machine"], "versions": versions,
            "walls": {name: a.get("wall_seconds") for p in parts
                      for name, a in p["summary"].get("particles", {}).items() if split_name(name)},
            "cloud_run": {name: p["dir"] for p in parts for name in p["summary"].get("particles", {})},
            "contacts": {name: a["contact_seconds"] for p in parts
                         for name, a in p["summary"].get("particles", {}).items() if "contact_seconds" in a},
            "flow_difference": _flow_difference(parts) if len(parts) > 1 else ("identical", 0.0),
            "two_way": two_way,
            "hold_steps": max((cc.stochastic.start_step for p in parts for cc in p["config"].particles
                               if cc.is_stochastic), default=0),
            "sweep": json.loads(sweep_file.read_text()) if sweep_file.exists() else None,
            "sweep_file": sweep_file,
            "cases": sorted({c for c, _ in clouds}, key=list(CASES.values()).index),
            "averages": {key: averages(ds, start) for key, ds in clouds.items()}}


def averages(ds, start: float) -> dict[str, float]:
    """Time averages after ``start`` of the cloud's scalars; running collision means at their last value."""
    sel = ds.where(ds.time >= start, drop=True) if float(ds.time.max()) >= start else ds
    out = {}
    for k in ds.data_vars:
        if ds[k].dims != ("time",):
            continue
        v = (ds[k].values[-1:] if k in ("r_pp", "r_fp_coll", "mean_relative_velocity", "mean_collision_angle",
                                        "collisions_total", "tau_fatp_t")
             else sel[k].values)
        v = v[np.isfinite(v)]
        out[k] = float(np.mean(v)) if v.size else math.nan
    return out


def table_rows(run: dict) -> list[dict]:
    wall = run["walls"]
    rows = []
    for (case, model), ds in run["clouds"].items():
        a = run["averages"][(case, model)]
        dps_wall = wall.get(f"{case}-dps")
        own = wall.get(f"{case}-{model}")
        rows.append({
            "case": case, "model": model, "particles": int(ds.attrs.get("particles", 0)), "St_t": a.get("st_t"),
            "R_fp": a.get("r_fp"), "R_fp Table 3": TABLE3[case][0] if model == REFERENCE else math.nan,
            "R_fp^coll": a.get("r_fp_coll"), "R_fp^coll Table 3": TABLE3[case][1] if model == REFERENCE else math.nan,
            "q_fp/(2 q_f@p^2)": a.get("qfp_ratio"), "Eq. 49": a.get("qfp_ratio_theory"),
            "q_p^2 [m^2/s^2]": a.get("q_p2"), "q_fp/2 (Eq. 50)": a.get("qp2_theory"),
            "f_c [1/s]": a.get("collision_frequency"), "Eq. 45 [1/s]": a.get("collision_frequency_eq45"),
            "Eq. 45 CS g0 [1/s]": a.get("collision_frequency_eq45_cs"),
            "f_c normalised": a.get("collision_frequency_normalised"), "Eq. 55": a.get("collision_frequency_eq55"),
            "R_pp coll": a.get("r_pp"), "mean angle [rad]": a.get("mean_collision_angle"),
            "mean |w| [m/s]": a.get("mean_relative_velocity"),
            "cost / DPS": (own / dps_wall) if own and dps_wall else math.nan,
            # pair statistics (running estimates: their last value) and ghost collisions
            "g(d)": _last(ds, "g_contact"), "n Gamma [1/s]": _last(ds, "collision_frequency_kernel"),
            "Eq. 45 g(d) [1/s]": a.get("collision_frequency_eq45_g"),
            "ghost f [1/s]": a.get("ghost_collision_frequency"),
        })
        r = rows[-1]
        # the collision rate taken apart: Eq. 45 (g0 = 1) times the excluded volume of a hard-sphere gas
        # (Carnahan-Starling g0 at the cloud's volume fraction) times what the flow adds to it (preferential
        # concentration, g(d)/g_CS); what is left is the relative velocity's departure from Eq. 45's
        r["g_CS"] = _ratio(r["Eq. 45 CS g0 [1/s]"], r["Eq. 45 [1/s]"])
        r["g(d) / g_CS"] = _ratio(r["g(d)"], r["g_CS"])
        r["f_c / Eq. 45 g(d)"] = _ratio(r["f_c [1/s]"], r["Eq. 45 g(d) [1/s]"])
        # the collisions in the budgets (statistics/collisions.py): with linear drag of time tau = tau_fp^F,
        # dq_p^2/dt = (q_fp - 2 q_p^2)/tau + S_p and dq_fp/dt = (2 q_f@p^2 - q_fp)/tau - q_fp/tau_f@p^t + S_fp,
        # so in a steady state q_p^2 - q_fp/2 = S_p tau/2 and S_fp moves q_fp by S_fp tau eta_r/(1 + eta_r)
        r.update(budget_terms(a))
    order = {m: i for i, m in enumerate(ALL_MODELS)}
    rows.sort(key=lambda r: (list(CASES.values()).index(r["case"]), order[r["model"]]))
    return rows


def budget_terms(a: dict) -> dict[str, float]:
    """The collision terms of a cloud's linear-drag budgets from its time averages ``a`` (:func:`averages`):
    ``S_fp``, ``S_p`` [m^2/s^3], ``S_p tau/2`` against ``q_p^2 - q_fp/2``, and ``S_fp tau_eff`` with
    ``tau_eff = tau eta_r/(1 + eta_r)`` [m^2/s^2]; NaN where an input is missing."""
    s_fp, s_p = a.get("collision_source_qfp"), a.get("collision_source_qp2")
    tau, eta = a.get("tau_fp_f"), a.get("eta_r")
    return {"S_fp [m^2/s^3]": s_fp, "S_p [m^2/s^3]": s_p,
            "q_p^2 - q_fp/2": (a["q_p2"] - a["q_fp"] / 2) if "q_p2" in a and "q_fp" in a else math.nan,
            "S_p tau/2": s_p * tau / 2 if _all_finite(s_p, tau) else math.nan,
            "S_fp tau_eff": s_fp * tau * eta / (1 + eta) if _all_finite(s_fp, tau, eta) else math.nan}


def _all_finite(*values) -> bool:
    return all(isinstance(v, numbers.Real) and math.isfinite(v) for v in values)


def _legend(ax) -> None:
    """A legend where something is drawn (a run of the variants alone has no DPS curve, say)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)


def _ratio(a, b) -> float:
    return a / b if _all_finite(a, b) and b != 0 else math.nan


def _last(ds, name: str) -> float:
    """The last finite value of a running estimate in a cloud's file (NaN if it has none)."""
    if name not in ds:
        return math.nan
    v = ds[name].values
    v = v[np.isfinite(v)]
    return float(v[-1]) if v.size else math.nan


def fig_pairs(run, out):
    """g(r) and <|w_r|>(r) of each case's DPS and CSOP clouds, with the collision rate the kernel gives."""
    plt = _plt()
    fig, axes = _per_case_axes(plt, run["cases"], rows=2, height=3.2)
    for col, case in enumerate(run["cases"]):
        for model in (REFERENCE, "csop-lfa", "csop-gfa", *VARIANTS):
            ds = run["clouds"].get((case, model))
            if ds is None or "g_r" not in ds:
                continue
            c, ls, _ = STYLE[model]
            axes[0][col].plot(ds.r_bin, ds.g_r, color=c, ls=ls, label=LABEL[model])
            axes[1][col].plot(ds.r_bin, ds.mean_abs_wr, color=c, ls=ls, label=LABEL[model])
        axes[0][col].axhline(1, color="0.6", lw=1)
        axes[0][col].axvline(1, color="0.6", lw=1, ls=":")
        axes[0][col].set(xlabel="$r/d_p$", ylabel="$g(r)$", title=f"{case}: radial distribution")
        axes[1][col].set(xlabel="$r/d_p$", ylabel=r"$\langle|w_r|\rangle(r)$ [m/s]",
                         title=f"{case}: radial relative velocity")
    _legend(axes[0][0])
    return _save(fig, out, "pair_statistics")


#: quantities of the table compared with the DPS cloud of the same case
VERSUS_DPS = ("q_p^2 [m^2/s^2]", "q_fp/(2 q_f@p^2)", "R_fp", "R_fp^coll", "f_c [1/s]", "R_pp coll",
              "mean angle [rad]", "mean |w| [m/s]")


def versus_dps_rows(rows: list[dict]) -> list[dict]:
    """Each stochastic cloud's numbers as relative differences from the DPS cloud of its case [%]."""
    dps = {r["case"]: r for r in rows if r["model"] == REFERENCE}
    out = []
    for r in rows:
        ref = dps.get(r["case"])
        if r["model"] == REFERENCE or ref is None:
            continue
        d = {"case": r["case"], "model": r["model"]}
        for k in VERSUS_DPS:
            a, b = r.get(k), ref.get(k)
            ok = _all_finite(a, b) and b != 0
            d[k] = f"{100 * (a - b) / abs(b):+.1f} %" if ok else "–"
        d["cost / DPS"] = r.get("cost / DPS")
        out.append(d)
    return out


def _fmt(v) -> str:
    if isinstance(v, float):
        return "–" if not math.isfinite(v) else f"{v:.4g}"
    return str(v)


def markdown_table(rows: list[dict], keys: list[str]) -> str:
    esc = lambda t: t.replace("|", "\\|")  # noqa: E731  (|w| inside a table cell)
    lines = ["| " + " | ".join(esc(k) for k in keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        lines.append("| " + " | ".join(esc(_fmt(r.get(k))) for k in keys) + " |")
    return "\n".join(lines)


# ------------------------------------------------------------------ figures
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _per_case_axes(plt, cases, rows=1, height=3.6):
    fig, axes = plt.subplots(rows, len(cases), figsize=(4.2 * len(cases), height * rows), constrained_layout=True,
                             squeeze=False)
    return fig, axes


def fig02(run, out):
    plt = _plt()
    fig, axes = _per_case_axes(plt, run["cases"])
    z = np.linspace(-5, 5, 200)
    for ax, case in zip(axes[0], run["cases"]):
        ds = run["clouds"].get((case, REFERENCE)) or next(d for (c, _), d in run["clouds"].items() if c == case)
        ax.semilogy(ds.component_bin, ds.pdf_v, "k-", label="particle $v_i/\\sigma_p$")
        ax.semilogy(ds.component_bin, ds.pdf_uf, "b--", label="fluid seen $u_{f@p,i}/\\sigma_f$")
        ax.semilogy(z, np.exp(-z**2 / 2) / np.sqrt(2 * np.pi), "r:", label="Gaussian N(0, 1)")
        ax.set(xlabel="velocity / standard deviation", ylabel="PDF", title=f"{case} (Fig. 2)", ylim=(1e-5, 1))
    axes[0][0].legend(fontsize=8)
    return _save(fig, out, "fig02_velocity_pdfs")


def fig04(run, out):
    plt = _plt()
    case = run["cases"][0]
    models = [m for m in (REFERENCE, "csop-lfa", "csop-gfa") if (case, m) in run["clouds"]]
    fig, axes = plt.subplots(1, len(models) + 1, figsize=(4.2 * (len(models) + 1), 3.8), constrained_layout=True,
                             squeeze=False)
    th = np.linspace(0, 2 * np.pi, 200)
    for ax, model in zip(axes[0], models):
        ds = run["clouds"][(case, model)]
        h = ds.impact_points.values
        if h.sum():
            ax.pcolormesh(ds.impact_bin, ds.impact_bin_2, h.T / h.sum(), shading="nearest", cmap="viridis")
        ax.plot(np.cos(th), np.sin(th), "w-", lw=1)
        ax.set(xlabel="$b_1/d_p$ (along $t_1$)", ylabel="$b_2/d_p$ (along $t_2$)", aspect="equal",
               title=f"{case} {LABEL[model]}: impact points (Fig. 4)")
    ax = axes[0][-1]
    for model in models:
        ds = run["clouds"][(case, model)]
        col, ls, _ = STYLE[model]
        ax.step(ds.b2_bin, ds.pdf_impact_b2, where="mid", color=col, ls=ls, label=LABEL[model])
    ax.axhline(1, color="0.5", lw=1, label="uniform on the cross-section")
    ax.set(xlabel="$(b/d_p)^2$", ylabel="PDF", ylim=(0, 1.6), title="squared impact parameter")
    ax.legend(fontsize=8)
    return _save(fig, out, "fig04_impact_points")


def fig06(run, out):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.5, 4.2), constrained_layout=True)
    sweep = run["sweep"]
    if sweep:
        for model, pts in sweep["seconds_per_iteration"].items():
            n = np.array(sweep["counts"])
            col, ls, mk = STYLE.get(model, ("0.5", "-", "x"))
            ax.loglog(n, pts, color=col, ls=ls, marker=mk, label=LABEL.get(model, "no collisions"))
        ax.set_title(f"cost per fluid iteration (Fig. 6)\n{sweep.get('machine', '')}", fontsize=9)
    else:
        ax.text(0.5, 0.5, "no cost sweep: run benchmarks/cost_sweep.py", ha="center", transform=ax.transAxes)
        ax.set_title("cost per fluid iteration (Fig. 6)")
    ax.set(xlabel="particles", ylabel="wall seconds per fluid step (10 sub-steps)")
    if sweep:
        ax.legend(fontsize=8)
    return _save(fig, out, "fig06_cost")


def _scatter(ax, run, x: str, y: str) -> None:
    """One marker per cloud at its averages ``(x, y)``: colour by model, shape by case, filled for DPS."""
    for (case, model), a in run["averages"].items():
        col = STYLE[model][0]
        ax.plot(a[x], a[y], marker=CASE_MARK[case], color=col, ls="none", mfc=col if model == REFERENCE else "none")


def fig07(run, out):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.5, 4.2), constrained_layout=True)
    eta = np.linspace(0.05, 4, 200)
    ax.plot(eta, eta / (1 + eta), "k-", label=r"Eq. 49: $\eta_r/(1+\eta_r)$")
    _scatter(ax, run, "eta_r", "qfp_ratio")
    for case, (rfp, _) in TABLE3.items():  # the paper's LES-DPS via R_fp^2 = eta_r/(1+eta_r)
        e = rfp**2 / (1 - rfp**2)
        ax.plot(e, e / (1 + e), marker=CASE_MARK[case], color="0.6", ls="none", ms=9, mfc="none")
    _legend_models(ax, run, extra=[("0.6", "paper LES-DPS (Table 3)")])
    ax.set(xlabel=r"$\eta_r = \tau^t_{f@p} / \tau^F_{fp}$", ylabel=r"$q_{fp} / (2 q^2_{f@p})$",
           title="fluid-particle covariance (Fig. 7)")
    return _save(fig, out, "fig07_qfp")


def fig08(run, out):
    plt = _plt()
    fig, axes = _per_case_axes(plt, run["cases"])
    for ax, case in zip(axes[0], run["cases"]):
        for model in (REFERENCE, "sop-lfa", "csop-lfa", *VARIANTS):
            ds = run["clouds"].get((case, model))
            if ds is None:
                continue
            col = STYLE[model][0]
            ax.plot(ds.coll_slip_bin, ds.pdf_collision_slip_1, color=col, ls="-", label=f"{LABEL[model]}: real")
            real = model == REFERENCE or model in REAL_PARTNER_VARIANTS  # partners that are particles of the cloud
            ax.plot(ds.coll_slip_bin, ds.pdf_collision_slip_2, color=col, ls="--",
                    label=f"{LABEL[model]}: {'partner' if real else 'fictitious'}")
        ax.set(xlabel=r"$|v - u_{f@p}|$ [m/s]", ylabel="PDF [s/m]", title=f"{case}: slip of colliding (Fig. 8)",
               xlim=(0, 1.2))
    _legend(axes[0][0])
    return _save(fig, out, "fig08_slip")


def fig09(run, out):
    plt = _plt()
    fig, axes = _per_case_axes(plt, run["cases"])
    hold = run["config"].numerics.time_step * run["hold_steps"]
    for ax, case in zip(axes[0], run["cases"]):
        for model in ALL_MODELS:
            ds = run["clouds"].get((case, model))
            if ds is None:
                continue
            col, ls, _ = STYLE[model]
            ax.plot(ds.time, ds.q_p2, color=col, ls=ls, label=LABEL[model])
        ds = run["clouds"].get((case, REFERENCE))
        if ds is not None:
            ax.plot(ds.time, ds.qp2_theory, color="0.6", lw=1, label="DPS $q_{fp}/2$ (Eq. 50)")
        ax.axvline(hold, color="0.8", lw=1)
        ax.set(xlabel="t [s]", ylabel=r"$q_p^2$ [m$^2$/s$^2$]", title=f"{case}: particle kinetic energy (Fig. 9)")
    _legend(axes[0][0])
    return _save(fig, out, "fig09_qp2")


def fig10(run, out):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.5, 4.2), constrained_layout=True)
    st = np.linspace(0.3, 7, 200)
    ax.plot(st, [correlation.sommerfeld(s) for s in st], "k-", label="Sommerfeld, Eq. 17")
    ax.plot(st, [correlation.zaichik(s, 0.4) for s in st], "k--", label="Zaichik et al., Eq. 53 (z = 0.4)")
    _scatter(ax, run, "st_t", "r_pp")
    for (case, model), a in run["averages"].items():
        if model == REFERENCE:
            ax.plot(a["st_t"], a["r_fp"] ** 2, marker="*", color="tab:green", ls="none", ms=9)
    for case, (rfp, _) in TABLE3.items():
        ax.plot(PAPER_ST[case], rfp**2, marker="*", color="0.6", ls="none", ms=9, mfc="none")
    _legend_models(ax, run, extra=[("tab:green", r"$R_{fp}^2$ of DPS (Eq. 51)"),
                                   ("0.6", r"$R_{fp}^2$ from Table 3 (Eq. 51)")])
    ax.set(xlabel=r"$St_t$", ylabel=r"$R_{pp}$ of colliding pairs", title="particle-particle correlation (Fig. 10)")
    return _save(fig, out, "fig10_rpp")


def _pdf_figure(run, out, var, binvar, xlabel, title, name, xlim=None):
    plt = _plt()
    fig, axes = _per_case_axes(plt, run["cases"])
    for ax, case in zip(axes[0], run["cases"]):
        for model in ALL_MODELS:
            ds = run["clouds"].get((case, model))
            if ds is None:
                continue
            col, ls, _ = STYLE[model]
            ax.plot(ds[binvar], ds[var], color=col, ls=ls, label=LABEL[model])
        ax.set(xlabel=xlabel, ylabel="PDF", title=f"{case}: {title}", xlim=xlim)
    _legend(axes[0][0])
    return _save(fig, out, name)


def fig13(run, out):
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    eta = np.linspace(0.05, 4, 200)
    axes[0].plot(eta, np.sqrt(eta) / (1 + eta), "k-", label=r"Eq. 55: $\sqrt{\eta_r}/(1+\eta_r)$")
    axes[0].plot(eta, np.sqrt(eta / (1 + eta)), "k--", label=r"uncorrelated ($R_{fp} = 0$): $\sqrt{\eta_r/(1+\eta_r)}$")
    _scatter(axes[0], run, "eta_r", "collision_frequency_normalised")
    _scatter(axes[1], run, "collision_frequency_eq45", "collision_frequency")
    lim = max(1.0, *(float(np.nanmax(ds.collision_frequency.values)) for ds in run["clouds"].values()))
    axes[1].plot([0, lim], [0, lim], "k-", lw=1, label="= Eq. 45 (g0 = 1)")
    for (case, model), a in run["averages"].items():  # the same with the dense-gas g0 at the cloud's alpha_p
        if model == REFERENCE and math.isfinite(a.get("collision_frequency_eq45_cs", math.nan)):
            axes[1].plot(a["collision_frequency_eq45"], a["collision_frequency_eq45_cs"], marker=CASE_MARK[case],
                         color="0.55", ls="none", ms=7, mfc="none")
    axes[1].plot([], [], marker="o", color="0.55", ls="none", mfc="none",
                 label="Eq. 45 with Carnahan-Starling g0 (DPS clouds)")
    _legend_models(axes[0], run)
    axes[0].set(xlabel=r"$\eta_r$", ylabel=r"$f_c / (4\sqrt{\pi} d_p^2 n_p \sigma_{f@p})$",
                title="normalised collision frequency (Fig. 13)")
    axes[1].set(xlabel="Eq. 45 with the cloud's R_fp [1/s]", ylabel="measured $f_c$ [1/s]",
                title="collision frequency against Eq. 45")
    axes[1].legend(fontsize=8)
    return _save(fig, out, "fig13_frequency")


def _legend_models(ax, run, extra=()):
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=STYLE[m][0], marker="o", ls="none", mfc=STYLE[m][0] if m == REFERENCE else "none",
                      label=LABEL[m]) for m in ALL_MODELS if any(k[1] == m for k in run["clouds"])]
    handles += [Line2D([], [], color="0.3", marker=CASE_MARK[c], ls="none", label=c) for c in run["cases"]]
    handles += [Line2D([], [], color=col, marker="*", ls="none", mfc="none", label=lab) for col, lab in extra]
    ax.legend(handles=handles + ax.get_legend_handles_labels()[0], fontsize=7)


def _save(fig, out: Path, name: str) -> Path:
    p = out / f"{name}.png"
    fig.savefig(p, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return p


# ------------------------------------------------------------------ the report
_CSS = """body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;line-height:1.4}
table{border-collapse:collapse;font-size:0.85em;margin:1em 0}th,td{border:1px solid #bbb;padding:2px 6px;
text-align:right}th{background:#eee}img{max-width:100%}pre{background:#f6f6f6;padding:0.5em;overflow-x:auto;
font-size:0.8em}"""


def html_page(markdown_text: str, folder: Path, title: str) -> str:
    """The report as one self-contained HTML page: the Markdown rendered, each PNG of ``folder`` embedded."""
    import base64
    import html
    import re

    from markdown_it import MarkdownIt

    body = MarkdownIt("js-default").render(markdown_text)

    def embed(m: re.Match) -> str:
        f = folder / m.group(1)
        if not f.is_file():
            return m.group(0)
        return 'src="data:image/png;base64,' + base64.b64encode(f.read_bytes()).decode("ascii") + '"'

    body = re.sub(r'src="([A-Za-z0-9_.-]+\.png)"', embed, body)
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{html.escape(title)}"
            f"</title><style>{_CSS}</style></head><body>\n{body}</body></html>\n")


def _wall_section(run: dict) -> list[str]:
    """Wall time of each run (steps, parts: fluid, particles, statistics, ...) and of each cloud."""
    md = ["## Wall time", ""]
    parts = run["parts"]
    for p in parts:
        s = p["summary"]
        t = s.get("timers", {})
        clouds = s.get("particles", {})
        coll_wall = sum(a.get("wall_seconds") or 0.0 for k, a in clouds.items() if split_name(k))
        dps = [a for k, a in clouds.items() if a.get("model") == REFERENCE or k.endswith("-" + REFERENCE)]
        known = [a["contact_seconds"] for a in dps if "contact_seconds" in a]
        contacts = (f"{sum(known):.0f} s" if dps and len(known) == len(dps) else
                    "not recorded (a run of an older version, or resumed from one)" if dps else "none (no DPS cloud)")
        head = f"`{p['dir']}`: " if len(parts) > 1 else ""
        md += [f"{head}{s.get('steps', '?')} fluid steps in {s.get('wall_seconds') or math.nan:.0f} s "
               f"({s.get('ms_per_step') or math.nan:.0f} ms per step); parts: "
               + ", ".join(f"{k} {v or 0.0:.0f} s" for k, v in t.items())
               + f"; of the particles, clouds of the reproduction {coll_wall:.0f} s, of which DPS collisions "
               f"{contacts}.", ""]
    if len(parts) > 1:
        total = sum(p["summary"].get("wall_seconds") or 0.0 for p in parts)
        sums: dict[str, float] = {}
        for p in parts:
            for k, v in p["summary"].get("timers", {}).items():
                sums[k] = sums.get(k, 0.0) + (v or 0.0)
        md += [f"All {len(parts)} runs together: {total:.0f} s ({total / 3600:.2f} h); parts: "
               + ", ".join(f"{k} {v:.0f} s" for k, v in sums.items()) + ".", ""]
    owners = run.get("cloud_run", {})
    apart = sorted(k for k in run["walls"] if (sp := split_name(k)) and sp[1] != REFERENCE
                   and owners.get(f"{sp[0]}-{REFERENCE}") not in (None, owners.get(k)))
    if apart:
        md += _apart_costs(run, apart, owners)
    md += ["| cloud | wall [s] | of which DPS collisions [s] |", "|---|---|---|"]
    md += [f"| {k} | {v:.1f} | {_fmt(run['contacts'].get(k, math.nan))} |" for k, v in run["walls"].items()
           if v is not None]
    return md + ["", "DPS collisions: finding, resolving and recording the contacts of every sub-step and the "
                 "fluid seen at the moved particles; the DPS push alone is the cloud's wall time less this. A "
                 "stochastic cloud's collisions run inside its push (one fused kernel), so its wall time is push "
                 "and collisions together.", ""]


def _apart_costs(run: dict, apart: list[str], owners: dict) -> list[str]:
    """What the ``cost / DPS`` of clouds timed in another run than their DPS cloud compares: the same machine
    (by the runs' ``run.json`` processor), or another one, with the tracers' wall time in both runs as a
    gauge of the machines' difference."""
    by_dir = {p["dir"]: p for p in run["parts"]}

    def processor(d) -> str:
        return str(by_dir[d]["machine"].get("processor", "?")) if d in by_dir else "?"

    def tracers(d) -> float:
        a = by_dir[d]["summary"].get("particles", {}).get("tracers", {}) if d in by_dir else {}
        return a.get("wall_seconds") or math.nan

    same = [k for k in apart if processor(owners[k]) == processor(owners[f"{split_name(k)[0]}-{REFERENCE}"])]
    md = []
    if same:
        md += [f"`cost / DPS` of {', '.join(f'`{k}`' for k in same)} is against the DPS cloud of another run of "
               "the same flow on the same processor: the two were not timed together.", ""]
    groups: dict[tuple, list[str]] = {}
    for k in apart:
        if k not in same:
            groups.setdefault((owners[k], owners[f"{split_name(k)[0]}-{REFERENCE}"]), []).append(k)
    for (own, ref), names in groups.items():
        md += [f"`cost / DPS` of {', '.join(f'`{k}`' for k in names)} is against the DPS cloud of a run on another "
               f"machine (`{processor(own)}`, the DPS cloud's `{processor(ref)}`), so it holds the machines' "
               f"difference too: the tracers, the same cloud in every run, took {tracers(own):.1f} s in `{own}` "
               f"and {tracers(ref):.1f} s in `{ref}`. The benchmarks of `docs/performance.md` give the costs "
               "measured side by side.", ""]
    return md


def _provenance(run: dict) -> list[str]:
    from .config import config_to_toml

    parts = run["parts"]
    md = []
    if len(parts) > 1:
        verdict, worst = run["flow_difference"]
        same = ("q_f^2(t) identical to the last bit in every run" if verdict == "identical" else
                f"q_f^2(t) differs between the runs by at most {worst:.2e} (relative)" if verdict == "differs"
                else f"q_f^2(t) {verdict}")
        if run.get("two_way"):
            md += [f"The clouds are two-way coupled and come from {len(parts)} runs, each cloud acting on a flow "
                   f"of its own (the same settings of {', '.join(FLOW_SECTIONS)}, the same start; "
                   f"{same.replace('identical to the last bit in every run', 'the same in every run')}): "
                   f"every model is compared with DPS as each changes its own flow; stocoll "
                   f"{', '.join(run['versions'])}.", ""]
        else:
            md += [f"The clouds come from {len(parts)} runs of one flow (same settings of "
                   f"{', '.join(FLOW_SECTIONS)}; {same}); stocoll {', '.join(run['versions'])}.", ""]
        if len(run["versions"]) > 1:
            md += ["**The runs were made with different versions of stocoll.**", ""]
    for p in parts:
        head = f" of `{p['dir']}`" if len(parts) > 1 else ""
        md += [f"## Machine and versions{head}", "", "```json", json.dumps(p["machine"], indent=2), "```", ""]
    for p in parts:
        head = f" of `{p['dir']}`" if len(parts) > 1 else ""
        md += [f"## Configuration{head}", "", "```toml", config_to_toml(p["config"]), "```", ""]
    return md


def write_report(run_dirs, sweep: str | Path | None = None, output: str | Path | None = None) -> Path:
    """Write ``report.md``, its figures and ``table.json``; returns the report's path.

    ``run_dirs``: a run directory, or several runs of the same flow whose clouds
    join one report (see :func:`load_runs`); ``sweep``: a ``cost_sweep.json``
    for Fig. 6 (default: a run directory's, if any); ``output``: the folder to
    write (default: ``report/`` in the first run directory)."""
    from .io import atomic_write
    from .io.jsonfile import write_json

    if isinstance(run_dirs, (str, Path)):
        run_dirs = [run_dirs]
    if len(run_dirs) > 1 and output is None:
        raise ValueError("several run directories: name the folder of the joined report with --output "
                         "(each run keeps its own report/)")
    run = load_runs(run_dirs, sweep)
    out = Path(output) if output is not None else run["dir"] / "report"
    out.mkdir(parents=True, exist_ok=True)
    figs = [fig02(run, out), fig04(run, out), fig06(run, out), fig07(run, out), fig08(run, out), fig09(run, out),
            fig10(run, out),
            _pdf_figure(run, out, "pdf_relative_velocity", "w_bin", "$|w| = |v_1 - v_2|$ [m/s]",
                        "relative velocity (Fig. 11)", "fig11_relative_velocity", (0, 1.2)),
            _pdf_figure(run, out, "pdf_collision_angle", "angle_bin", "angle between $v_1$ and $v_2$ [rad]",
                        "collision angle (Fig. 12)", "fig12_collision_angle"),
            fig13(run, out), fig_pairs(run, out)]
    rows = table_rows(run)
    cfg = run["config"]
    sources = ", ".join(f"`{d}`" for d in run["dirs"])
    md = [f"# Reproduction report: {cfg.name}", "",
          *(f"- `{p['dir']}`: {p['config'].description}" for p in run["parts"]), "",
          f"Built by `stocoll report` from {sources} alone. Averages over t >= "
          f"{cfg.output.averages_start_time:g} s; collision PDFs and running means from "
          f"t = {cfg.output.pdf_start_time:g} s.", "",
          "## Table 3 and the theory, per case and model", "",
          markdown_table([r for r in rows if r["model"] == REFERENCE],
                         ["case", "particles", "St_t", "R_fp", "R_fp Table 3", "R_fp^coll", "R_fp^coll Table 3"]),
          "", markdown_table(rows, ["case", "model", "R_fp", "R_fp^coll", "q_fp/(2 q_f@p^2)", "Eq. 49",
                                    "q_p^2 [m^2/s^2]", "q_fp/2 (Eq. 50)", "f_c [1/s]", "Eq. 45 [1/s]",
                                    "Eq. 45 CS g0 [1/s]", "f_c normalised", "Eq. 55", "R_pp coll", "mean angle [rad]", "mean |w| [m/s]",
                                    "cost / DPS"]), "",
          "`Eq. 45`: with `g0 = 1` (the paper's); `Eq. 45 CS g0`: times the Carnahan-Starling `g0` at the "
          "cloud's volume fraction. `cost / DPS`: wall time spent advancing the cloud (push and collisions) over "
          "the DPS cloud of the same case, in the same run.", "",
          "## Pair statistics: the collision kernel", "",
          markdown_table(rows, ["case", "model", "f_c [1/s]", "n Gamma [1/s]", "g(d)", "g_CS", "g(d) / g_CS",
                                "Eq. 45 [1/s]", "Eq. 45 g(d) [1/s]", "f_c / Eq. 45 g(d)", "ghost f [1/s]"]), "",
          "`g(d)`: the radial distribution function in [d_p, 1.05 d_p); `n Gamma`: the collision frequency of the "
          "kinetic kernel `Gamma = 2 pi d_p^2 g(d) <|w_r|>(d)` (Sundaram & Collins 1997; Wang et al. 2000); "
          "`g_CS`: the Carnahan-Starling `g0` of a hard-sphere gas at the cloud's volume fraction (the excluded "
          "volume); `g(d) / g_CS`: what the flow adds to it (preferential concentration); "
          "`Eq. 45 g(d)`: Eq. 45 with the measured `g(d)` for `g0`; `ghost f`: contacts per particle and second "
          "the straight paths would have had without collisions (DPS). Running estimates from the pair "
          "statistics' samples (`output.pair_statistics`).", "",
          "## The collisions in the budgets of q_fp and q_p^2", "",
          markdown_table(rows, ["case", "model", "S_fp [m^2/s^3]", "S_p [m^2/s^3]", "S_p tau/2", "q_p^2 - q_fp/2",
                                "S_fp tau_eff", "q_fp/(2 q_f@p^2)", "q_p^2 [m^2/s^2]"]), "",
          "`S_fp`, `S_p`: the rates at which the collisions change `q_fp = <v.u_f>` and `q_p^2`, from each "
          "real participant's change in the records. With linear drag (`tau = tau_fp^F`) a steady state has "
          "`q_p^2 - q_fp/2 = S_p tau/2` (Eq. 50 plus the collisions' energy) and the collisions move `q_fp` by "
          "`S_fp tau_eff`, `tau_eff = tau eta_r/(1 + eta_r)`; pairs of the cloud (DPS) keep the energy, "
          "`S_p = 0`.", "",
          "## The stochastic models against DPS", "",
          "Difference from the DPS cloud of the same case (the same particles on the same flow):", "",
          markdown_table(versus_dps_rows(rows), ["case", "model", *VERSUS_DPS, "cost / DPS"]), "",
          "## Figures", ""]
    for f in figs:
        md += [f"![{f.stem}]({f.name})", ""]
    md += _wall_section(run) + _provenance(run)
    path = out / "report.md"
    with atomic_write(path) as tmp:
        tmp.write_text("\n".join(md))
    with atomic_write(out / "report.html") as tmp:
        tmp.write_text(html_page("\n".join(md), out, title=f"stocoll reproduction report: {cfg.name}"))
    write_json(out / "table.json", rows, indent=1)  # strict JSON: missing values are null
    # relative to the report, so that a report committed with its runs rebuilds from any clone
    write_json(out / SOURCES, {"runs": [_relative(d, out) for d in run["dirs"]],
                               "sweep": _relative(run["sweep_file"], out) if run["sweep"] is not None else None},
               indent=1)
    return path


def _relative(path: Path, folder: Path) -> str:
    import os

    return Path(os.path.relpath(Path(path).resolve(), Path(folder).resolve())).as_posix()


def rebuild_report(folder: str | Path, output: str | Path) -> Path:
    """Write the report of ``folder`` again into ``output`` from the runs its ``sources.json`` names
    (paths relative to ``folder``); returns the new report's path. Comparing the two ``table.json``
    checks that a committed report follows from its committed runs."""
    folder = Path(folder)
    try:
        src = json.loads((folder / SOURCES).read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"{folder} holds no {SOURCES}: it was not written by write_report, or by an "
                                "older stocoll; build it again with 'stocoll report RUN_DIR... --output "
                                f"{folder}'") from None
    sweep = folder / src["sweep"] if src.get("sweep") else None
    return write_report([folder / r for r in src["runs"]], sweep, output)
