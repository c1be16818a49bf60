"""Figures drawn only from saved output."""

from __future__ import annotations

from pathlib import Path

from .collisions import plot_collisions
from .fluid import plot_fluid, plot_particles


def plot_run(run_dir: str | Path) -> list[Path]:
    """The summary figures of a run into ``<run_dir>/figures``: the flow, the particles and the collisions;
    returns their paths."""
    run_dir = Path(run_dir)
    out = run_dir / "figures"
    out.mkdir(exist_ok=True)
    return plot_fluid(run_dir, out) + plot_particles(run_dir, out) + plot_collisions(run_dir, out)


__all__ = ["plot_collisions", "plot_fluid", "plot_particles", "plot_run"]
