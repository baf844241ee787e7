"""Lazy re-exports for package ``__init__`` modules, so importing a package stays fast."""

from __future__ import annotations

import importlib
from collections.abc import Callable


def lazy_exports(package: str, exports: dict[str, str]) -> Callable[[str], object]:
    """A module ``__getattr__`` that imports ``exports[name]`` on first access to ``name``.

    Examples
    --------
    In a package's ``__init__.py``::

        _EXPORTS = {"open_dataset": "suctionkit.dataset.layout"}
        __getattr__ = lazy_exports(__name__, _EXPORTS)
    """

    def __getattr__(name: str):
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(module), name)

    return __getattr__
