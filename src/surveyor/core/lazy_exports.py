"""Lazy package exports (PEP 562): a package's public names, imported on first access.

Importing a package stays cheap: the CLI starts fast, and numba modules (slow to import) load
only when something they define is used. Each package's ``__init__`` lists its public names and
the submodule defining each; :func:`attach` builds the module-level ``__getattr__`` that imports
that submodule the first time a name is asked for and caches the value in the package's
namespace (later lookups are plain attribute reads), and ``__dir__`` listing them.

Only the standard library is imported here: every package's ``__init__`` imports this module.
"""

from __future__ import annotations

import importlib
import sys
import types
from collections.abc import Callable, Iterable, Mapping


def attach(
    package: str, exports: Mapping[str, str], modules: Iterable[str] = ()
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package`` (pass ``__name__``).

    ``exports`` maps each public name to the submodule that defines it, relative to the package
    (``"map_builder"``); ``modules`` are submodules exported as themselves (``core.se2``).

    A name that is also the name of its submodule (``eval.ate`` holds ``ate``) stays the
    exported object: on the submodule's first import the import system binds the submodule to
    that name in the package, and the package's class is switched to one that keeps the
    export instead (the documented way to customise a module's attribute setting).
    """
    pkg = sys.modules[package]
    as_modules = frozenset(modules)
    names = frozenset(exports) | as_modules

    def __getattr__(name: str) -> object:
        if name in as_modules:
            value: object = importlib.import_module(f"{package}.{name}")
        elif name in exports:
            value = getattr(importlib.import_module(f"{package}.{exports[name]}"), name)
        else:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        setattr(pkg, name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(pkg)) | names)

    shadowed = frozenset(name for name, sub in exports.items() if sub == name)
    if shadowed:
        pkg.__class__ = _keeping_exports(shadowed)
    return __getattr__, __dir__


def _keeping_exports(shadowed: frozenset[str]) -> type[types.ModuleType]:
    class _Package(types.ModuleType):
        def __setattr__(self, name: str, value: object) -> None:
            if (
                name in shadowed
                and isinstance(value, types.ModuleType)
                and value.__name__ == f"{self.__name__}.{name}"
            ):
                value = getattr(value, name)
            super().__setattr__(name, value)

    return _Package
