"""Figures drawn only from saved output."""

from .fluid import plot_run

__all__ = ["plot_run"]
