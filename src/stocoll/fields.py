"""Validated settings: the base of every configuration section, shared by the config and the components.

A component that has settings of its own (a stochastic collision model, ...)
declares them as a :class:`Section` beside its code; the configuration schema
(``stocoll.config.schema``, exposed as :mod:`stocoll.config`) composes the sections.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["Section", "setting"]


class Section(BaseModel):
    """Base of all sections: unknown keys are errors, values are validated on assignment."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False)


def setting(default, unit: str, description: str, **constraints):
    """A field with its unit (shown in the generated configuration reference) and its allowed range."""
    return Field(default, description=description, json_schema_extra={"unit": unit}, **constraints)
