"""Command line: thin wrappers over the Python API (no physics here).

    stocoll run [CONFIG] [--set key=value ...] [--output DIR] [--overwrite]
    stocoll run --resume RUN_DIR

Failures while running print one message (also written to the run's
``log.txt``) and exit with status 1; a run stopped by Ctrl-C or SIGTERM
writes its checkpoint, says "interrupted" and exits with 128 + the signal's
number (130 for Ctrl-C).
    stocoll check CONFIG
    stocoll presets
    stocoll plot RUN_DIR
    stocoll reproduce [--scale full|reduced|smoke] [--cases I,II,III,IV] [--coupling one-way|two-way]
                      [--models paper|all|LIST] [--flow paper|calibrated|table3] [--output DIR]
    stocoll report RUN_DIR [RUN_DIR ...] [--sweep FILE] [--output DIR]
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import click

DEFAULT_PRESET = "demo"
log = logging.getLogger("stocoll")


def _run_errors() -> tuple[type, ...]:
    """Failures of a run that have a clear message of their own (no traceback)."""
    from .collisions import CovarianceError
    from .collisions.dps import InelasticCollapse
    from .fluid import SimulationDiverged
    from .particles.domain import GhostLayerError
    from .simulation import RunError

    return SimulationDiverged, CovarianceError, RunError, InelasticCollapse, GhostLayerError


def _setup_errors() -> tuple[type, ...]:
    """Failures before any work (bad config, run directory, checkpoint): one message, exit status 1."""
    from .config import ConfigError
    from .io.checkpoint import CheckpointError
    from .io.rundir import RunDirectoryError
    from .simulation import ResumeError

    return ConfigError, CheckpointError, RunDirectoryError, ResumeError, FileNotFoundError


def _execute(sim, progress) -> None:
    """Run ``sim``; a failure is logged (terminal and log.txt) with where its statistics are, and exits 1; an
    interrupted run exits with 128 + the signal's number."""
    try:
        sim.run(progress=progress)
    except _run_errors() as err:
        where = f" The statistics up to the failure are in {sim.run_dir}." if sim.run_dir else ""
        log.error("Error at step %d: %s%s", sim.fluid.step_index, err, where)
        raise click.exceptions.Exit(1) from None
    if sim.interrupted:
        raise click.exceptions.Exit(128 + sim.interrupted)


def _setup_logging(run_dir: Path | None, verbose: bool) -> None:
    from .parallel import world

    root = logging.getLogger("stocoll")
    root.handlers.clear()
    rank0 = world().is_root  # on MPI ranks rank 0 logs for all (every rank has the same reduced numbers)
    root.setLevel((logging.DEBUG if verbose else logging.INFO) if rank0 else logging.CRITICAL)
    h = logging.StreamHandler(sys.stderr)
    h.setFormatter(logging.Formatter("%(message)s"))
    root.addHandler(h)
    if run_dir is not None and rank0:
        run_dir.mkdir(parents=True, exist_ok=True)
        fh = logging.FileHandler(run_dir / "log.txt")
        fh.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
        root.addHandler(fh)
    root.propagate = False


def _rank0() -> bool:
    """Whether this process is rank 0 (or the only one)."""
    from .parallel import world

    return world().is_root


def _quiet_unless_rank0() -> None:
    """On MPI ranks other than 0, leave with status 1 without a message: rank 0 prints the one message."""
    from .parallel import world

    if not world().is_root:
        raise click.exceptions.Exit(1)


def _load(config: str, overrides):
    from .config import ConfigError, load_config

    try:
        return load_config(config, overrides)
    except ConfigError as err:
        raise click.ClickException(str(err)) from None


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="stocoll")
def main():
    """stocoll: Euler-Lagrange LES of particle-laden turbulence with collisions."""


@main.command()
@click.argument("config", required=False)
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="Override a parameter, e.g. --set run.stop_time=2.0 (repeatable).")
@click.option("--output", "run_dir", type=click.Path(file_okay=False, path_type=Path),
              help="Run directory (default: <run.output_dir>/<name>-<UTC time>).")
@click.option("--resume", "resume_dir", type=click.Path(exists=True, file_okay=False, path_type=Path),
              help="Continue the run in this directory from its checkpoint.")
@click.option("--overwrite", is_flag=True,
              help="Use --output even if it holds files: they are moved aside to <DIR>.replaced-<time>, not deleted.")
@click.option("--progress/--no-progress", default=None, help="Progress bar (default: when on a terminal).")
@click.option("--plot/--no-plot", default=True, help="Draw the summary figures at the end.")
@click.option("-v", "--verbose", is_flag=True)
def run(config, overrides, run_dir, resume_dir, progress, plot, verbose, overwrite):
    """Run CONFIG (a TOML file or a preset name; default: the 'demo' preset).

    Under ``mpiexec -n P`` the run is spread over P ranks (runs without DPS clouds; rank 0 writes the files)."""
    from .simulation import Simulation

    if resume_dir is not None:
        if config or overrides or run_dir or overwrite:
            raise click.UsageError("--resume takes the run directory only (its config.toml is used)")
        _setup_logging(resume_dir, verbose)
        try:
            sim = Simulation.resume(resume_dir)
        except _setup_errors() as err:
            log.error("Error: cannot resume %s: %s", resume_dir, err)
            raise click.exceptions.Exit(1) from None
        log.info("resuming %s at step %d", resume_dir, sim.fluid.step_index)
    else:
        cfg = _load(config or DEFAULT_PRESET, overrides)
        try:
            sim = Simulation(cfg, run_dir=run_dir, overwrite=overwrite)
        except _setup_errors() as err:
            _quiet_unless_rank0()
            raise click.ClickException(str(err)) from None
        _setup_logging(sim.run_dir, verbose)
    _execute(sim, progress)
    if plot:
        from .plotting import plot_run

        if sim.writes:
            figures = plot_run(sim.run_dir)
            for f in figures:
                logging.getLogger("stocoll").info("figure: %s", f)
    if sim.writes:
        click.echo(f"output: {sim.run_dir.resolve()}")


@main.command()
@click.argument("config")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE")
def check(config, overrides):
    """Validate CONFIG and print the resolved setup and derived quantities; no run."""
    from .config import config_to_toml
    from .derived import derived_quantities, preflight

    cfg = _load(config, overrides)
    p = preflight(cfg)
    click.echo(f"# {config}: " + ("cannot run" if p.errors else "valid") + "\n")
    for line in derived_quantities(cfg):
        click.echo(line)
    if p.errors:
        raise click.ClickException(f"{config} cannot run:\n" + "\n".join(f"  {e}" for e in p.errors))
    click.echo("\n# resolved configuration\n")
    click.echo(config_to_toml(cfg))


@main.command()
def presets():
    """List the presets shipped with stocoll."""
    from .config import preset_description, preset_names

    for name in preset_names():
        click.echo(f"{name:10s} {preset_description(name)}")


@main.command()
@click.argument("run_dir", type=click.Path(exists=True, file_okay=False, path_type=Path))
def plot(run_dir):
    """Redraw the summary figures of RUN_DIR from its saved output."""
    from .plotting import plot_run

    if not _rank0():
        return
    if not (run_dir / "statistics.nc").is_file():
        raise click.ClickException(f"{run_dir} holds no statistics.nc: not a run directory, or its run has not "
                                   f"written statistics yet (they are written with each checkpoint)")
    for f in plot_run(run_dir):
        click.echo(f"figure: {f}")


@main.command()
@click.option("--scale", type=click.Choice(["full", "reduced", "smoke"]), default="reduced", show_default=True,
              help="full: the paper's particle counts; reduced: a fifth of them; smoke: a tiny end-to-end check.")
@click.option("--cases", default="I,II,III,IV", show_default=True, help="Comma-separated subset of I, II, III, IV.")
@click.option("--output", "run_dir", type=click.Path(file_okay=False, path_type=Path),
              help="Run directory (default: <output_dir>/reproduce-<scale>-<UTC time>). If it holds a checkpoint "
                   "of the same reproduction, the run resumes from it.")
@click.option("--coupling", type=click.Choice(["one-way", "two-way"]), default="one-way", show_default=True,
              help="two-way: every case and model in a flow of its own (its drag acts on it), one run each in "
                   "RUN_DIR/<case>-<model>/, one report of them all.")
@click.option("--models", default="paper", show_default=True,
              help="Comma-separated collision models of each case: 'paper' (dps, sop-lfa, sop-gfa, csop-lfa, "
                   "csop-gfa), 'all' (those and the variants neighbour-lfa, pairs-lfa, pairs-lfa-cs, pairs-lfa-cs-sub2, "
                   "pairs-lfa-cs-push, pairs-lfa-cs-nearest, pairs-lfa-cs-closest, pairs-lfa-cs-nearest-dt5, csop-acceleration-lfa, csop-fluid-acc-lfa and csop-fluid-acc-corr-lfa), or a list of them.")
@click.option("--flow", type=click.Choice(["paper", "calibrated", "table3"]), default="paper", show_default=True,
              help="paper: the hit preset's forcing; calibrated: hit-calibrated's, whose unstated forcing settings "
                   "give the longest Lagrangian time of the fluid seen within the paper's band; table3: "
                   "hit-table3's, chosen between the two so that DPS gives Table 3's R_fp.")
@click.option("--progress/--no-progress", default=None)
@click.option("-v", "--verbose", is_flag=True)
def reproduce(scale, cases, run_dir, coupling, models, flow, progress, verbose):
    """Run the paper's four cases with DPS, SOP and CSOP (LFA, GFA) on one flow, then write the report.

    Under ``mpiexec -n P`` the run is spread over P ranks; rank 0 writes the files and the report."""
    from .config import load_config
    from .reproduction import ALL_MODELS, MODELS, build_config
    from .simulation import Simulation

    chosen_models = {"paper": MODELS, "all": ALL_MODELS}.get(models) or tuple(
        m.strip() for m in models.split(",") if m.strip())
    chosen = tuple(c.strip() for c in cases.split(",") if c.strip())
    if not chosen:
        raise click.ClickException(f"--cases {cases!r}: choose at least one of I, II, III, IV (comma-separated)")
    if coupling == "two-way":
        _reproduce_two_way(scale, chosen, run_dir, progress, verbose, flow, chosen_models)
        return
    try:
        cfg = load_config(build_config(scale, chosen, chosen_models, flow=flow))
    except ValueError as err:
        raise click.ClickException(str(err)) from None
    try:
        if run_dir is not None and (run_dir / "checkpoint.npz").exists():
            sim = Simulation.resume(run_dir)
            if sim.config.name != cfg.name or len(sim.config.particles) != len(cfg.particles):
                raise click.ClickException(f"{run_dir} holds another run ({sim.config.name!r}); choose a new --output")
            _setup_logging(run_dir, verbose)
            log.info("resuming %s at step %d", run_dir, sim.fluid.step_index)
        else:
            sim = Simulation(cfg, run_dir=run_dir)
            _setup_logging(sim.run_dir, verbose)
    except _setup_errors() as err:
        _quiet_unless_rank0()
        raise click.ClickException(str(err)) from None
    _execute(sim, progress)
    if not sim.writes:
        return
    from .plotting import plot_run
    from .report import write_report

    plot_run(sim.run_dir)
    click.echo(f"report: {write_report(sim.run_dir).resolve()}")


def _finished(run_dir: Path, steps: int) -> bool:
    """Whether ``run_dir`` holds a run that ran all its ``steps`` (an interrupted one writes its summary too)."""
    import json

    try:
        s = json.loads((run_dir / "summary.json").read_text())
    except (FileNotFoundError, ValueError):
        return False
    return not s.get("interrupted") and int(s.get("final_step", -1)) >= steps


def _reproduce_two_way(scale, cases, run_dir, progress, verbose, flow="paper", models=None) -> None:
    """``stocoll reproduce --coupling two-way``: one run per case and model under ``run_dir``, run (or resumed,
    or skipped when finished) in turn, then one report of them all in ``run_dir/report``."""
    from .config import load_config
    from .io.rundir import default_run_directory
    from .reproduction import MODELS, build_two_way_configs
    from .simulation import Simulation, _on_root

    try:
        configs = {key: load_config(d) for key, d in build_two_way_configs(scale, cases, models or MODELS, flow=flow).items()}
    except ValueError as err:
        raise click.ClickException(str(err)) from None
    first = next(iter(configs.values()))
    from .parallel import world

    comm = world()
    if run_dir is None:
        run_dir = _on_root(comm, lambda: default_run_directory(first.run.output_dir, first.name))
    run_dir = Path(run_dir)
    subs = []
    for key, cfg in configs.items():
        sub = run_dir / key
        subs.append(sub)
        if _finished(sub, cfg.total_steps):
            continue  # finished earlier: resuming the reproduction skips it
        try:
            if (sub / "checkpoint.npz").exists():
                sim = Simulation.resume(sub)
                if sim.config.name != cfg.name:
                    raise click.ClickException(f"{sub} holds another run ({sim.config.name!r}); choose a new --output")
            else:
                sim = Simulation(cfg, run_dir=sub)
            _setup_logging(sim.run_dir, verbose)
            log.info("two-way reproduction: %s (%d of %d)", key, len(subs), len(configs))
        except _setup_errors() as err:
            _quiet_unless_rank0()
            raise click.ClickException(str(err)) from None
        _execute(sim, progress)
    if not comm.is_root:
        return
    from .plotting import plot_run
    from .report import write_report

    for sub in subs:
        plot_run(sub)
    click.echo(f"report: {write_report(subs, output=run_dir / 'report').resolve()}")


@main.command()
@click.argument("run_dirs", nargs=-1, required=True, metavar="RUN_DIR...",
                type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--sweep", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="cost_sweep.json of benchmarks/cost_sweep.py for Fig. 6 (default: RUN_DIR/cost_sweep.json).")
@click.option("--output", type=click.Path(file_okay=False, path_type=Path),
              help="Folder to write the report to (default: RUN_DIR/report/; required with several RUN_DIRs).")
def report(run_dirs, sweep, output):
    """Write report.md (the paper's figures and Table 3) from the saved output of a reproduction.

    Several RUN_DIRs of the same flow (a reproduction run in parts, e.g. --cases I,II and --cases III,IV)
    join one report; runs of different flows are refused."""
    from .report import write_report

    if not _rank0():  # post-processing of files: rank 0 writes them, the other ranks of an mpiexec wait
        return
    try:
        click.echo(f"report: {write_report(list(run_dirs), sweep, output).resolve()}")
    except (ValueError, FileNotFoundError) as err:
        raise click.ClickException(str(err)) from None


if __name__ == "__main__":  # pragma: no cover
    main()
