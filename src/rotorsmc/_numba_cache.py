"""Numba's disk cache, invalidated by a change to any source a cached function was compiled from.

Numba stamps a cached function with its own source file only. The kernel inlines the plant,
the controllers, the reference and the disturbances from other modules, so after an edit to,
say, ``vehicle.py`` numba would load the old machine code of ``kernel.run_one`` and silently
fly the old plant (numba issue #1833). The locators here stamp every function defined in the
package with one hash of its module's *import closure* instead (:func:`closure_stamp`: the
module and every package module it imports, transitively, at module level), which covers
every global a compiled function can read. Editing a module outside that closure (the CLI,
the studies, the scenario loader, the docs) recompiles nothing. Where the cache lives is
numba's usual choice (``NUMBA_CACHE_DIR`` if set, else the package's ``__pycache__``, else the
user-wide cache directory).

The kernels made per composition (:mod:`rotorsmc.kernel_variants`) are copies of template
functions carrying ``_rotorsmc_kernel_key`` and ``_rotorsmc_kernel_dir``: :class:`KernelLocator`
caches each in its kernel's own folder, stamped with that key (which holds the closure stamp).

Only functions whose source lies under a registered root are affected; a user's own
``@njit(cache=True)`` functions keep numba's behaviour.
"""

from __future__ import annotations

import hashlib
import os
import re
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


_RELATIVE_IMPORT = re.compile(r"^from (\.+)([\w.]*) import (\([^)]*\)|[^\n#]*)", re.M)
"""A relative import at column 0: the module-level ones (an import inside a function, or under
``if TYPE_CHECKING:``, is indented, and is not run when the module is imported)."""


@cache
def _package_imports(path: Path, root: Path) -> tuple[Path, ...]:
    """The files under ``root`` that ``path`` imports relatively at module level (read once
    per process: every compiled function's stamp is made when it is decorated; a regular
    expression, as parsing every module's syntax tree took ~0.4 s of ``import rotorsmc``)."""
    parts = list(path.relative_to(root).with_suffix("").parts)
    found = []
    for match in _RELATIVE_IMPORT.finditer(path.read_text(encoding="utf-8")):
        dots, module, names = match.groups()
        base = parts[: len(parts) - len(dots)]
        module = base + (module.split(".") if module else [])
        imported = [n.split(" as ")[0].strip() for n in names.strip("()").split(",")]
        for name in [module] + [module + [n] for n in imported if n]:
            for cand in (
                root.joinpath(*name).with_suffix(".py"),
                root.joinpath(*name, "__init__.py"),
            ):
                if name and cand.is_file():
                    found.append(cand)
    return tuple(found)


def transitive(start: Path, imports) -> list[Path]:
    """``start`` and every file ``imports(file)`` reaches from it, in the order first met."""
    seen: list[Path] = []
    stack = [start]
    while stack:
        p = stack.pop()
        if p not in seen:
            seen.append(p)
            stack += imports(p)
    return seen


@cache
def closure_files(py_file: str) -> tuple[Path, ...]:
    """``py_file`` and every module of its root it imports, transitively (sorted)."""
    path = Path(os.path.realpath(py_file))
    root = Path(_root_of(str(path)) or path.parent)
    return tuple(sorted(transitive(path, lambda p: _package_imports(p, root))))


@cache
def closure_stamp(py_file: str) -> str:
    """SHA-256 over the relative paths and bytes of :func:`closure_files` of ``py_file``."""
    path = Path(os.path.realpath(py_file))
    root = Path(_root_of(str(path)) or path.parent)
    digest = hashlib.sha256()
    for p in closure_files(py_file):
        digest.update(p.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(_file_digest(p))
        digest.update(b"\0")
    return digest.hexdigest()


@cache
def _file_digest(path: Path) -> bytes:
    return hashlib.sha256(path.read_bytes()).digest()


def _root_of(py_file: str) -> str | None:
    path = os.path.realpath(py_file)
    for root in _roots:
        if path.startswith(root + os.sep):
            return root
    return None


def _package_locator(base: type) -> type:
    """``base`` restricted to files under a registered root, stamped with the closure's hash."""

    class PackageLocator(base):  # type: ignore[misc, valid-type]
        _rotorsmc_package = True

        def get_source_stamp(self):
            return ("rotorsmc-package", closure_stamp(self._py_file))

        @classmethod
        def from_function(cls, py_func, py_file):
            if getattr(py_func, "_rotorsmc_kernel_key", None) is not None:
                return None
            if _root_of(py_file) is None:
                return None
            return super().from_function(py_func, py_file)

    PackageLocator.__name__ = PackageLocator.__qualname__ = f"Package{base.__name__}"
    return PackageLocator


def _kernel_locator(base: type) -> type:
    class KernelLocator(base):  # type: ignore[misc, valid-type]
        """A kernel copy's functions: in the kernel's own folder, stamped with its key."""

        _rotorsmc_package = True

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self._key = py_func._rotorsmc_kernel_key
            self._cache_path = py_func._rotorsmc_kernel_dir

        def get_cache_path(self):
            return self._cache_path

        def get_source_stamp(self):
            return ("rotorsmc-kernel", self._key)

        def get_disambiguator(self):
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func, py_file):
            if getattr(py_func, "_rotorsmc_kernel_key", None) is None:
                return None
            self = cls(py_func, py_file)
            # No fall-through to numba's other locators for a kernel's copy: they would cache
            # every kernel's copy of a function under one key beside the template module.
            self.ensure_cache_path()
            return self

    return KernelLocator


def _numba_names(*names: str) -> type | None:
    for name in names:
        found = getattr(caching, name, None)
        if found is not None:
            return found
    return None


def install(root: Path | str = PACKAGE_ROOT) -> bool:
    """Stamp the functions under ``root`` with their closure's hash (idempotent).

    Must run before the functions are decorated (``rotorsmc/__init__`` calls it first).
    Returns False, leaving numba's own behaviour, if this numba's caching internals differ.
    """
    impl = _numba_names("CacheImpl", "_CacheImpl")
    bases = [
        _numba_names("UserProvidedCacheLocator", "_UserProvidedCacheLocator"),
        _numba_names("InTreeCacheLocator", "_InTreeCacheLocator"),
        _numba_names("UserWideCacheLocator", "_UserWideCacheLocator"),
    ]
    locator = _numba_names("_CacheLocator", "CacheLocator")
    classes = getattr(impl, "_locator_classes", None)
    if impl is None or locator is None or any(b is None for b in bases):
        return False
    if not isinstance(classes, list):
        return False
    real = os.path.realpath(root)
    if real not in _roots:
        _roots.append(real)
    if not any(getattr(c, "_rotorsmc_package", False) for c in classes):
        classes[:0] = [_kernel_locator(locator)] + [_package_locator(b) for b in bases]
    return True


def dispatcher_state(dispatcher) -> str:
    """``ready`` (compiled in this process), ``cached`` (loads from the disk cache),
    ``compile`` or ``unknown`` for one numba dispatcher (cheap: reads its cache index; see
    :mod:`rotorsmc.compile_status`)."""
    try:
        from numba.core import caching, config
    except ImportError:  # pragma: no cover - numba is a dependency
        return "unknown"
    if config.DISABLE_JIT:
        return "ready"
    overloads = getattr(dispatcher, "overloads", None)
    if overloads is None:
        return "unknown"
    if len(overloads):
        return "ready"
    cache = getattr(dispatcher, "_cache", None)
    if isinstance(cache, caching.NullCache):
        return "compile"  # caching off: every process compiles
    cache_file = getattr(cache, "_cache_file", None)
    try:
        # Numba's own checks on load: the index's numba version and source stamp (a
        # mismatch gives an empty index), then an entry whose key ends with this machine's
        # codegen magic tuple and the function's bytecode hashes, and its data file.
        index = cache_file._load_index()
        key_tail = cache._index_key(None, dispatcher.targetctx.codegen())[1:]
        folder = cache._cache_path
        for key, data_name in index.items():
            if tuple(key[1:]) == tuple(key_tail) and os.path.exists(
                os.path.join(folder, data_name)
            ):
                return "cached"
    except Exception:  # noqa: BLE001 - numba internals differ: say nothing
        return "unknown"
    return "compile"
