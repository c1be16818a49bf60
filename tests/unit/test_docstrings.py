"""Every public name of the API reference (the modules listed in docs/api.rst, their ``__all__``) has a docstring,
and so has every public method and property of its public classes."""

import importlib
import inspect
import re
from pathlib import Path

import pytest

API = Path(__file__).resolve().parents[2] / "docs" / "api.rst"
MODULES = re.findall(r"^   (stocoll[\w.]*)$", API.read_text(), flags=re.M)


def public_objects():
    for name in MODULES:
        module = importlib.import_module(name)
        yield name, module
        for member in getattr(module, "__all__", ()):
            obj = getattr(module, member)
            if inspect.isclass(obj) or inspect.isroutine(obj):
                yield f"{name}.{member}", obj
                if inspect.isclass(obj) and obj.__module__.startswith("stocoll"):
                    for attr, value in vars(obj).items():
                        if attr.startswith("_") or not (inspect.isroutine(value) or isinstance(value, property)
                                                        or isinstance(value, (classmethod, staticmethod))):
                            continue
                        yield f"{name}.{member}.{attr}", getattr(obj, attr)


def test_the_reference_lists_modules():
    assert len(MODULES) >= 20 and "stocoll.collisions" in MODULES


@pytest.mark.parametrize("module", MODULES)
def test_every_public_name_has_a_docstring(module):
    missing = [name for name, obj in public_objects() if name.startswith(module + ".") or name == module
               if not (inspect.getdoc(obj) or "").strip()]
    # names of a sub-module listed separately are checked under it
    missing = [m for m in missing if not any(m.startswith(o + ".") and o != module and o.startswith(module)
                                             for o in MODULES)]
    assert not missing, f"public names without a docstring: {missing}"
