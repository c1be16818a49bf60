"""Sphinx extension of stocoll's docs: registry tables, and a warning for every public name without a docstring.

``{registry-table} stocoll.collisions.COLLISION_MODELS`` renders the names a configuration accepts for one
choice, each with the component that implements it (linked to its API page) and the first line of its
docstring. Under ``sphinx -W`` an undocumented public object fails the build.
"""

from __future__ import annotations

import importlib
import inspect
import re
from pathlib import Path

from docutils import nodes
from sphinx import addnodes
from docutils.statemachine import StringList
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

logger = logging.getLogger(__name__)

DOCS = Path(__file__).resolve().parents[1]

#: the examples' arguments in the docs build: CI sizes, each a few seconds to a minute on two cores
EXAMPLE_ARGUMENTS = {
    "getting_started.py": ["--count", "20000", "--stop-time", "0.1", "--grid", "32",
                           "--output", str(DOCS / "_build" / "example-runs" / "getting-started")],
    "compare_models.py": ["--count", "20000", "--stop-time", "0.2", "--grid", "32"],
    "collisions_from_numpy.py": ["--particles", "20000", "--steps", "60"],
    "custom_collision_model.py": [],
}


def example_arguments(gallery_conf, script_vars) -> list[str]:
    """The command-line arguments an example runs with in the docs build (sphinx-gallery's ``reset_argv``)."""
    return EXAMPLE_ARGUMENTS.get(Path(script_vars["src_file"]).name, [])


def _resolve(dotted: str):
    module, _, name = dotted.rpartition(".")
    return getattr(importlib.import_module(module), name)


def _summary(obj) -> str:
    doc = inspect.getdoc(obj) or ""
    return " ".join(doc.split("\n\n", 1)[0].split())


def _target(obj) -> str | None:
    """The public path of ``obj`` in the API reference (a package or module that lists it in ``__all__``)."""
    module = getattr(obj, "__module__", "") or ""
    name = getattr(obj, "__qualname__", getattr(obj, "__name__", ""))
    parts = module.split(".")
    for i in range(2, len(parts) + 1):
        package = importlib.import_module(".".join(parts[:i]))
        if name in getattr(package, "__all__", ()):
            return f"{'.'.join(parts[:i])}.{name}"
    return None


def _inline(text: str) -> list[nodes.Node]:
    """``literal`` spans of a docstring line as literal nodes, the rest as text."""
    text = re.sub(r":[\w:]+:`~?([^`]+)`", lambda m: "``" + m.group(1).rsplit(".", 1)[-1] + "``", text)
    out = []
    for i, part in enumerate(re.split(r"``(.+?)``", text)):
        if part:
            out.append(nodes.literal(text=part) if i % 2 else nodes.Text(part))
    return out


def _xref(target: str, role: str) -> nodes.Node:
    """A reference to a documented Python object, shown by its last name."""
    ref = addnodes.pending_xref("", refdomain="py", reftype=role, reftarget=target, refexplicit=False,
                                refwarn=True)
    ref += nodes.literal(text=target.rsplit(".", 1)[-1], classes=["xref", "py", f"py-{role}"])
    return ref


def _component(obj) -> tuple[list[nodes.Node], list[nodes.Node]]:
    """(component cell, description cell) of one registry entry."""
    if not (inspect.isclass(obj) or inspect.isfunction(obj)):  # an instance: a tableau, a kernel set
        kind = type(obj)
        target = _target(kind)
        cell = [_xref(target, "class") if target else nodes.literal(text=kind.__qualname__),
                nodes.Text(" "), nodes.literal(text=str(getattr(obj, "name", "")))]
        return cell, _inline(getattr(obj, "reference", None) or _summary(kind))
    target = _target(obj)
    if target:
        cell = [_xref(target, "class" if inspect.isclass(obj) else "func")]
    else:
        cell = [nodes.literal(text=obj.__qualname__)]
    return cell, _inline(_summary(obj))


def _table(header: list[str], rows: list[list[list[nodes.Node]]], widths: list[int]) -> nodes.table:
    table = nodes.table()
    group = nodes.tgroup(cols=len(header))
    table += group
    group += [nodes.colspec(colwidth=w) for w in widths]

    def row(cells):
        r = nodes.row()
        for content in cells:
            entry = nodes.entry()
            entry += nodes.paragraph("", "", *content)
            r += entry
        return r

    head = nodes.thead()
    head += row([[nodes.Text(h)] for h in header])
    body = nodes.tbody()
    body += [row(cells) for cells in rows]
    group += [head, body]
    return table


class RegistryTable(SphinxDirective):
    """A table of one registry: the configuration name, the component, what it is."""

    required_arguments = 1
    has_content = False

    def run(self):
        registry = _resolve(self.arguments[0])
        rows = []
        for name, obj in registry.items():
            cell, what = _component(obj)
            rows.append([[nodes.literal(text=name)], cell, what])
        para = nodes.paragraph()
        para += [nodes.Text("configuration key: "), nodes.literal(text=registry.parameter)]
        return [para, _table(["name", "component", "what it is"], rows, [18, 32, 50])]


class PublicData(SphinxDirective):
    """The data objects of a module's ``__all__`` (registries, tableaux, constants), which autodoc skips when
    the module imports them: each as a ``py:data`` with its type and what it holds."""

    required_arguments = 1
    has_content = False

    def run(self):
        from stocoll.registry import Registry

        module = importlib.import_module(self.arguments[0])
        lines = []
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if inspect.isclass(obj) or inspect.isroutine(obj) or inspect.ismodule(obj):
                continue
            kind = type(obj)
            target = _target(kind)
            lines += [f".. py:data:: {name}", f"   :module: {module.__name__}"]
            if target:
                lines += [f"   :type: {target}"]
            lines += [""]
            if isinstance(obj, Registry):
                names = ", ".join(f"``{k}``" for k in obj)
                lines += [f"   The {obj.kind}s by name, for the configuration key ``{obj.parameter}``: {names}.",
                          "   Register a new one with ``register(name)``; see :doc:`/models`."]
            else:
                text = getattr(obj, "reference", None) or _summary(kind)
                lines += [f"   ``{getattr(obj, 'name', name)}``: {text}"]
            lines += [""]
        if not lines:
            return []
        container = nodes.container()
        self.state.nested_parse(StringList(lines, source=self.arguments[0]), self.content_offset, container)
        return container.children


def _require_docstring(app, what, name, obj, options, lines):
    """Warn (an error under -W) when a public object the reference documents has no docstring."""
    short = name.rsplit(".", 1)[-1]
    if short.startswith("_") or what in ("attribute", "data", "property"):
        return
    if not any(line.strip() for line in lines):
        logger.warning("public %s %s has no docstring", what, name, type="stocoll", subtype="docstring")


def setup(app):
    app.add_directive("registry-table", RegistryTable)
    app.add_directive("public-data", PublicData)
    app.connect("autodoc-process-docstring", _require_docstring)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
