"""Registries: a config name resolved to the component class that implements it.

Every choice a user makes by name (a collision model, a frequency algorithm,
an ``R_pp`` model, a drag law, an interpolation, an integrator, a forcing,
an SGS model) is looked up in one :class:`Registry`; no other code branches
on those names. A new component is a class registered from anywhere, a
user's script included::

    from stocoll.collisions import COLLISION_MODELS, CollisionModel

    @COLLISION_MODELS.register("sticky")
    class Sticky(CollisionModel):
        ...

after which ``collisions = "sticky"`` is a valid configuration value.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterator, Mapping
from typing import Any, Callable

__all__ = ["Registry", "UnknownComponent"]


class UnknownComponent(ValueError):
    """A name that is not in its registry (the message names the parameter, the value and the choices)."""


class Registry(Mapping):
    """Name -> component, in registration order.

    Parameters
    ----------
    kind : str
        What the entries are ("collision model", ...), for messages.
    parameter : str
        The config key the names come from (``particles.collisions``), for messages.
    """

    def __init__(self, kind: str, parameter: str):
        self.kind = kind
        self.parameter = parameter
        self._entries: dict[str, Any] = {}

    def register(self, name: str, component: Any = None, *, replace: bool = False) -> Callable:
        """Register ``component`` under ``name`` (or use as a class decorator: ``@REGISTRY.register(name)``)."""
        if not isinstance(name, str) or not name:
            raise ValueError(f"{self.kind} name {name!r}: must be a non-empty string")

        def add(obj):
            if name in self._entries and not replace and self._entries[name] is not obj:
                raise ValueError(f"{self.kind} {name!r} is already registered ({self._entries[name]!r}); "
                                 f"pass replace=True to replace it")
            self._entries[name] = obj
            if isinstance(obj, type) and "name" not in vars(obj):  # its registered name, unless it sets its own
                obj.name = name
            return obj

        return add if component is None else add(component)

    def unregister(self, name: str) -> None:
        """Remove the entry ``name`` if there is one (no error otherwise)."""
        self._entries.pop(name, None)

    def resolve(self, name: str) -> Any:
        """The component registered as ``name``; :class:`UnknownComponent` naming the choices otherwise."""
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            raise UnknownComponent(self.unknown_message(name)) from None

    def unknown_message(self, name: Any, with_parameter: bool = True) -> str:
        """``<parameter> = <name>: unknown <kind> (did you mean ...?); allowed: ...``."""
        choices = ", ".join(repr(k) for k in self._entries)
        lower = {k.lower(): k for k in self._entries}
        close = ([lower[str(name).lower()]] if str(name).lower() in lower
                 else difflib.get_close_matches(str(name), list(self._entries), n=1))
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        head = f"{self.parameter} = {name!r}: " if with_parameter else ""
        return f"{head}unknown {self.kind}{hint}; allowed: {choices}"

    def __getitem__(self, name: str) -> Any:
        return self.resolve(name)

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}: {', '.join(self._entries)})"
