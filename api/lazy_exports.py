"""A package's public face loaded on first use: the ``__getattr__`` and ``__dir__`` (PEP 562) of
a package ``__init__`` whose names live in its submodules (``docs/design.md`` §1: the faces are
for users; hoverkit itself imports every name from its home module).

Importing the package imports none of those modules, so importing one submodule (which runs
the package's ``__init__`` first) does not import the others; a name is imported from its home
when it is first asked for and kept in the package's namespace, so the next look-up is a plain
attribute."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from importlib import import_module
from typing import Any


def lazy_exports(
    namespace: dict[str, Any],
    homes: Mapping[str, str],
    *,
    computed: Mapping[str, Callable[[], Any]] | None = None,
    adapt: Callable[[str, Any], Any] | None = None,
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for the package whose ``globals()`` is ``namespace``.

    ``homes`` maps each public name to the module that defines it (absolute, or relative to
    the package: ``".verdict"``); ``computed`` maps names whose value a function makes on
    first use (``__version__``); ``adapt(name, value)`` gives the value the face holds for a
    name of ``homes`` (the public API's argument checks), the module's own object by default.
    An unknown name raises ``AttributeError`` as a module's attribute does."""
    package = namespace["__name__"]
    computed = dict(computed or {})

    def __getattr__(name: str):
        if name in computed:
            value = computed[name]()
        elif name in homes:
            value = getattr(import_module(homes[name], package), name)
            if adapt is not None:
                value = adapt(name, value)
        else:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(homes) | set(computed))

    return __getattr__, __dir__
