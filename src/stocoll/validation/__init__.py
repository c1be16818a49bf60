"""Analytic and published validation problems, kept as library code."""

from .taylor_green import load_tgv_reference, taylor_green_2d_exact, tgv_config

__all__ = ["load_tgv_reference", "taylor_green_2d_exact", "tgv_config"]
