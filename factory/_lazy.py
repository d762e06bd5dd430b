"""Lazy package namespaces (PEP 562): a package's public names are imported from their
modules on first use, so ``import factory`` (and any sub-package) costs almost nothing.

A package lists its names and where they live, then takes its ``__getattr__`` and
``__dir__`` from :func:`lazy_namespace`::

    _LAZY = {"run": (".api", "run")}
    __getattr__, __dir__ = lazy_namespace(__name__, _LAZY, __all__, globals())

A name not in the table that is a sub-module of the package (``factory.cells``) is
imported as that module. Each value is kept in the package's namespace once imported.

>>> ns: dict[str, object] = {}
>>> get, names = lazy_namespace("json", {"dumps_": (".decoder", "JSONDecoder")}, ["dumps_"], ns)
>>> get("dumps_").__name__, get("scanner").__name__, "dumps_" in ns, names()
('JSONDecoder', 'json.scanner', True, ['dumps_', 'scanner'])
>>> get("nothing")
Traceback (most recent call last):
...
AttributeError: module 'json' has no attribute 'nothing'
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable, Iterable, Mapping
from typing import Any

__all__ = ["lazy_namespace"]


def lazy_namespace(
    package: str,
    names: Mapping[str, tuple[str, str]],
    public: Iterable[str],
    namespace: dict[str, Any],
    before: Callable[[str], None] | None = None,
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The module ``__getattr__`` and ``__dir__`` of ``package``: ``names`` maps a public
    name to (module, relative to ``package``; attribute); ``public`` is the package's
    ``__all__``; ``namespace`` its ``globals()``; ``before(name)`` runs before a listed name
    is imported (the top package uses it to register the built-in kinds first)."""
    listed = tuple(public)

    def __getattr__(name: str) -> Any:
        """A public name, imported from its module on first use, or a sub-module."""
        if name in names:
            if before is not None:
                before(name)
            module, attr = names[name]
            value = getattr(importlib.import_module(module, package), attr)
        elif not name.startswith("__") and importlib.util.find_spec(f"{package}.{name}") is not None:
            value = importlib.import_module(f"{package}.{name}")
        else:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted({*namespace, *listed})

    return __getattr__, __dir__
