"""Numba's disk cache, invalidated by any change to the package's sources.

Numba stamps a cached function with its own source file only. The kernel inlines the plant,
the controllers, the reference and the disturbances from other modules, so after an edit to,
say, ``vehicle.py`` numba would load the old machine code of ``kernel.run_one`` and silently
fly the old plant (numba issue #1833). The locators here stamp every function defined in the
package with one hash of all the package's ``.py`` files instead, so any edit recompiles
everything once. Where the cache lives is numba's usual choice (``NUMBA_CACHE_DIR`` if set,
else the package's ``__pycache__``, else the user-wide cache directory).

Only functions whose source lies under a registered root are affected; a user's own
``@njit(cache=True)`` functions keep numba's behaviour.
"""

from __future__ import annotations

import hashlib
import os
from functools import cache
from pathlib import Path

from numba.core import caching

PACKAGE_ROOT = Path(__file__).resolve().parent
_roots: list[str] = []


@cache
def source_stamp(root: str) -> str:
    """SHA-256 over the relative paths and bytes of every ``.py`` file under ``root``."""
    digest = hashlib.sha256()
    base = Path(root)
    for path in sorted(base.rglob("*.py")):
        digest.update(path.relative_to(base).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()


def _root_of(py_file: str) -> str | None:
    path = os.path.realpath(py_file)
    for root in _roots:
        if path.startswith(root + os.sep):
            return root
    return None


def _package_locator(base: type) -> type:
    """``base`` restricted to files under a registered root, stamped with the root's hash."""

    class PackageLocator(base):  # type: ignore[misc, valid-type]
        _rotorsmc_package = True

        def get_source_stamp(self):
            return ("rotorsmc-package", source_stamp(self._package_root))

        @classmethod
        def from_function(cls, py_func, py_file):
            root = _root_of(py_file)
            if root is None:
                return None
            self = super().from_function(py_func, py_file)
            if self is not None:
                self._package_root = root
            return self

    PackageLocator.__name__ = PackageLocator.__qualname__ = f"Package{base.__name__}"
    return PackageLocator


def _numba_names(*names: str) -> type | None:
    for name in names:
        found = getattr(caching, name, None)
        if found is not None:
            return found
    return None


def install(root: Path | str = PACKAGE_ROOT) -> bool:
    """Stamp the functions under ``root`` with its source hash (idempotent).

    Must run before the functions are decorated (``rotorsmc/__init__`` calls it first).
    Returns False, leaving numba's own behaviour, if this numba's caching internals differ.
    """
    impl = _numba_names("CacheImpl", "_CacheImpl")
    bases = [
        _numba_names("UserProvidedCacheLocator", "_UserProvidedCacheLocator"),
        _numba_names("InTreeCacheLocator", "_InTreeCacheLocator"),
        _numba_names("UserWideCacheLocator", "_UserWideCacheLocator"),
    ]
    classes = getattr(impl, "_locator_classes", None)
    if impl is None or any(b is None for b in bases) or not isinstance(classes, list):
        return False
    real = os.path.realpath(root)
    if real not in _roots:
        _roots.append(real)
    if not any(getattr(c, "_rotorsmc_package", False) for c in classes):
        classes[:0] = [_package_locator(b) for b in bases]
    return True
