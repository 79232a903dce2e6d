"""The files a run reads besides its scenario file: recorded tables and users' code.

A resume key (a sweep's fingerprint and run ids, an audit's fingerprint) must cover
everything that made a stored result. The scenario's TOML text is one part; the others are
the data files of its tabulated signals (CSV, Parquet) and the Python files of its plug-ins
(the file that defines each plug-in class or function, and the modules that file imports
from its own folder, found by reading its ``import`` statements). :func:`input_files` finds
them by walking the scenario's frozen parameter objects; :func:`inputs_digest` hashes their
contents (not their paths or times: a copied folder resumes, an edited file does not).
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import hashlib
import sys
import types
from pathlib import Path

_OWN_PACKAGES = ("rotorsmc", "numpy", "numba", "builtins", "math")
"""Modules whose code is the installation's, not a user's (not part of an input key)."""


def _user_module_file(module_name: str | None) -> Path | None:
    if not module_name or module_name.split(".")[0] in _OWN_PACKAGES:
        return None
    path = getattr(sys.modules.get(module_name), "__file__", None)
    return Path(path) if path and Path(path).is_file() else None


def local_imports(path: Path) -> list[Path]:
    """The Python files in ``path``'s folder (or below it) that ``path`` imports, and theirs,
    recursively (``import helper``, ``from helper import f``, ``from .helper import f``,
    ``import pkg.mod``); ``path`` first."""
    from ._numba_cache import transitive

    root = path.resolve().parent

    def imports(p: Path) -> tuple[Path, ...]:
        try:
            st = p.stat()
        except OSError:
            return ()
        return _file_imports(p, root, st.st_mtime_ns, st.st_size)

    return transitive(path.resolve(), imports)


@functools.lru_cache(maxsize=1024)
def _file_imports(p: Path, root: Path, mtime_ns: int, size: int) -> tuple[Path, ...]:
    """The files under ``root`` that ``p`` imports; parsed once per version of ``p`` (its
    modification time and size are part of the key): a kernel's key reads a plug-in's
    imports at every run."""
    try:
        tree = ast.parse(p.read_bytes(), filename=str(p))
    except (OSError, SyntaxError, ValueError):
        return ()  # what cannot be parsed was refused when it was imported
    out = []
    for node in ast.walk(tree):
        names: list[tuple[Path, str]] = []
        if isinstance(node, ast.Import):
            names = [(root, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = root if node.level == 0 else p.parent
            for _ in range(max(node.level - 1, 0)):
                base = base.parent
            mod = node.module or ""
            names = [(base, mod)] if mod else []
            names += [(base, f"{mod}.{a.name}".lstrip(".")) for a in node.names]
        for folder, dotted in names:
            target = folder.joinpath(*dotted.split("."))
            for candidate in (target.with_suffix(".py"), target / "__init__.py"):
                if candidate.is_file() and root in candidate.resolve().parents:
                    out.append(candidate.resolve())
    return tuple(out)


def input_files(obj: object) -> list[Path]:
    """Every data file and user's Python file that ``obj`` (a scenario, a controller, any
    frozen parameter object) reads, each once, in a deterministic order."""
    from .disturbance import Tabulated
    from .reference import TabulatedReference

    data: list[Path] = []
    code: list[Path] = []
    seen: set[int] = set()

    def walk(x: object) -> None:
        if id(x) in seen or isinstance(x, (str, bytes, int, float, complex, type(None))):
            return
        seen.add(id(x))
        if isinstance(x, (Tabulated, TabulatedReference)):
            data.append(Path(x.file))
        if isinstance(x, (types.FunctionType, type)):
            f = _user_module_file(getattr(x, "__module__", None))
            if f is not None:
                code.append(f)
            return
        if hasattr(x, "py_func"):  # a numba dispatcher: its Python function's module
            walk(x.py_func)
            return
        if dataclasses.is_dataclass(x):
            walk(type(x))
            for f in dataclasses.fields(x):
                walk(getattr(x, f.name, None))
        elif isinstance(x, (tuple, list, frozenset, set)):
            for v in x:
                walk(v)
        elif isinstance(x, dict):
            for v in x.values():
                walk(v)

    walk(obj)
    files: list[Path] = []
    for p in data:
        if p not in files:
            files.append(p)
    for c in code:
        for p in local_imports(c):
            if p not in files:
                files.append(p)
    return files


def file_digest(path: Path) -> str:
    """SHA-256 of the bytes of ``path`` ('missing' when it cannot be read: a Dask worker's
    uploaded copy, or a file removed since it was loaded)."""
    h = hashlib.sha256()
    try:
        with Path(path).open("rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return "missing"
    return h.hexdigest()


def inputs_digest(obj: object) -> str:
    """A hash of the contents of :func:`input_files` (``""`` when there are none), each under
    its file name: the part of a resume key that the scenario's own text does not cover."""
    files = input_files(obj)
    if not files:
        return ""
    parts = sorted(f"{p.name}:{file_digest(p)}" for p in files)
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:32]


def code_stamp() -> str:
    """A hash of rotorsmc's own Python files: what made a stored result besides its inputs
    (the loaders' defaults, the design pipeline, the simulator). A resume key holds it, so a
    folder of results from other code is refused, not resumed with runs of two versions."""
    from ._numba_cache import PACKAGE_ROOT, source_stamp

    return source_stamp(str(PACKAGE_ROOT))[:32]
