"""Faces that import their names on first use (PEP 562), for the subpackages whose modules are
heavy (torch, pybullet, numba): ``travlib --help`` and a stage that needs one name load none of
the others.

A face defines ``_EXPORTS = {module: (name, ...)}`` (``module`` relative to the face, ``"._x"`` or
``"..metrics"``) and takes its ``__getattr__``, ``__dir__`` and ``__all__`` from :func:`lazy_face`.
"""

from __future__ import annotations

import importlib


def lazy_face(package: str, exports: dict[str, tuple[str, ...]], namespace: dict):
    """``(__getattr__, __dir__, __all__)`` of the face ``package`` whose names are ``exports``;
    ``namespace`` is the face's ``globals()`` (a name is stored there once imported)."""
    module_of = {name: module for module, names in exports.items() for name in names}
    names = sorted(module_of)

    def __getattr__(name: str):
        module = module_of.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module, package), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(names))

    return __getattr__, __dir__, names
