"""What differs between two configurations, and whether it changes the physics.

Execution settings change how a run goes, not what it computes: the
``[output]`` and ``[run]`` sections, the name and description, and
:data:`EXECUTION_ONLY` of ``[numerics]``. Everything else is physics: a
resumed run refuses to change it.
"""

from __future__ import annotations

from typing import Any

from .schema import SimulationConfig

#: settings of the physics sections that change how fast a run goes, not what it computes
EXECUTION_ONLY = {"numerics": ("threads", "fft_parallelism", "particle_sort_every", "cfl_warn", "cfl_abort",
                               "decomposition")}
#: sections and top-level keys that are execution settings as a whole
EXECUTION_SECTIONS = ("output", "run", "name", "description")


def _flatten(value: Any, prefix: str, out: dict) -> dict:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(v, f"{prefix}.{k}" if prefix else k, out)
    elif isinstance(value, list):
        out[f"{prefix}.#"] = len(value)
        for i, v in enumerate(value):
            _flatten(v, f"{prefix}.{i}", out)
    else:
        out[prefix] = value
    return out


def is_execution_setting(key: str) -> bool:
    """Whether the dotted ``key`` (``numerics.threads``, ``output.statistics.every``) leaves the physics alone."""
    head, _, rest = key.partition(".")
    if head in EXECUTION_SECTIONS:
        return True
    return rest.split(".")[0] in EXECUTION_ONLY.get(head, ())


def config_differences(a: SimulationConfig, b: SimulationConfig) -> list[tuple[str, Any, Any]]:
    """``(dotted key, value in a, value in b)`` for every setting that differs, in key order."""
    fa = _flatten(a.model_dump(), "", {})
    fb = _flatten(b.model_dump(), "", {})
    return [(k, fa.get(k), fb.get(k)) for k in sorted(set(fa) | set(fb)) if fa.get(k) != fb.get(k)]


def physics_differences(a: SimulationConfig, b: SimulationConfig) -> list[tuple[str, Any, Any]]:
    """The differences of :func:`config_differences` that change the physics."""
    return [d for d in config_differences(a, b) if not is_execution_setting(d[0])]
