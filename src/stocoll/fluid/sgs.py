"""Sub-grid-scale models, chosen by name (:data:`SGS_MODELS`).

A model hands the right-hand side the coefficient its fused kernel needs;
``None`` means no sub-grid stress (DNS) and skips the six strain transforms.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..registry import Registry

#: sub-grid models: name -> class with ``from_config(sgs_config, grid_spacing)``
SGS_MODELS = Registry("sub-grid model", "sgs.model")


@dataclass(frozen=True)
class Smagorinsky:
    """Smagorinsky eddy viscosity (paper Eq. 5).

    ``nu_sgs = (C_S Delta)^2 sqrt(2 S_ij S_ij)`` [m^2/s], ``tau^m_ij = -2 rho_f nu_sgs S_ij``;
    the sub-grid stress adds to the molecular one, so it dissipates energy.

    Parameters
    ----------
    constant : float
        ``C_S`` (dimensionless), paper value 0.12.
    filter_width : float
        ``Delta`` [m], the grid spacing.
    """

    constant: float
    filter_width: float
    name: str = "smagorinsky"

    @classmethod
    def from_config(cls, config, spacing: float) -> "Smagorinsky":
        """From the ``[sgs]`` section and the grid spacing [m] (the filter width)."""
        return cls(constant=config.constant, filter_width=spacing)

    @property
    def cdelta2(self) -> float:
        """``(C_S Delta)^2`` [m^2]."""
        return (self.constant * self.filter_width) ** 2


@dataclass(frozen=True)
class NoSGS:
    """No sub-grid model: the equations are solved as DNS."""

    name: str = "none"

    @classmethod
    def from_config(cls, config, spacing: float) -> "NoSGS":
        """The model from the ``[sgs]`` section (nothing to read: ``config`` and ``spacing`` are unused)."""
        return cls()

    @property
    def cdelta2(self) -> None:
        """Always ``None`` (no sub-grid stress, so the right-hand side skips the strain transforms)."""
        return None


SGS_MODELS.register("smagorinsky", Smagorinsky)
SGS_MODELS.register("none", NoSGS)
