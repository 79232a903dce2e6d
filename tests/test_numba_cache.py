"""The disk cache follows edits of every module a compiled function can read (its module's import
closure), not only the caller's file, and nothing else."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import rotorsmc
from rotorsmc import _numba_cache
from rotorsmc.compiled import runner as kernel

SCRIPT = """
import sys
sys.path.insert(0, {root!r})
from rotorsmc import _numba_cache
_numba_cache.install({pkg!r})
from pkg.caller import outer
print(outer(), sum(outer._cache_hits.values()))
"""


def _write_callee(pkg: Path, value: int) -> None:
    (pkg / "callee.py").write_text(
        textwrap.dedent(
            f"""
            from numba import njit

            @njit(cache=True, inline="always")
            def inner():
                return {value}
            """
        )
    )


def _run(root: Path) -> tuple[int, int]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    script = SCRIPT.format(root=str(root), pkg=str(root / "pkg"))
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, check=True
    )
    value, hits = out.stdout.split()
    return int(value), int(hits)


def test_edit_in_another_module_recompiles_the_caller(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "caller.py").write_text(
        textwrap.dedent(
            """
            from numba import njit
            from .callee import inner

            @njit(cache=True)
            def outer():
                return inner() + 0
            """
        )
    )
    _write_callee(pkg, 1)
    assert _run(tmp_path) == (1, 0)  # compiled and cached
    assert _run(tmp_path) == (1, 1)  # loaded from the cache
    _write_callee(pkg, 2)  # caller.py untouched
    assert _run(tmp_path) == (2, 0)  # numba alone would load the stale 1 here
    assert _run(tmp_path) == (2, 1)


def test_edit_outside_the_callers_import_closure_recompiles_nothing(tmp_path: Path) -> None:
    """GIVEN a package whose loader module imports the compiled caller (as the CLI and the
    scenario loader import the kernel) WHEN only the loader is edited THEN the caller loads
    from the cache; an edit of the callee still recompiles it."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "caller.py").write_text(
        "from numba import njit\nfrom .callee import inner\n\n\n"
        "@njit(cache=True)\ndef outer():\n    return inner() + 0\n"
    )
    (pkg / "loader.py").write_text("from .caller import outer\nMESSAGE = 'one'\n")
    _write_callee(pkg, 1)
    assert _run(tmp_path) == (1, 0)
    (pkg / "loader.py").write_text("from .caller import outer\nMESSAGE = 'another message'\n")
    assert _run(tmp_path) == (1, 1)  # loaded: the loader is not in the caller's closure
    _write_callee(pkg, 3)
    assert _run(tmp_path) == (3, 0)


def test_package_functions_are_stamped_with_their_modules_import_closure() -> None:
    locator = kernel.run_one._cache._impl.locator
    stamp = _numba_cache.closure_stamp(kernel.__file__)
    assert locator.get_source_stamp() == ("rotorsmc-package", stamp)
    assert Path(rotorsmc.__file__).resolve().parent == _numba_cache.PACKAGE_ROOT
    assert len(stamp) == 64
    names = {p.relative_to(_numba_cache.PACKAGE_ROOT).as_posix() for p in
             _numba_cache.closure_files(kernel.__file__)}  # fmt: skip
    # What the kernel reads is in it ...
    for module in ("compiled/runner.py", "compiled/closed_loop.py", "compiled/run_model.py",
                   "compiled/stepper.py", "compiled/logging.py", "compiled/plant.py",
                   "compiled/laws.py",
                   "compiled/disturbances.py", "compiled/signals.py", "conventions.py",
                   "compiled/layout.py", "compiled/trig.py"):  # fmt: skip
        assert module in names
    # ... and what only drives it (loaders, CLI, studies, plug-in loading) is not.
    for module in ("scenario.py", "schema.py", "cli.py", "simulation.py", "plugins.py"):
        assert module not in names
    assert not any(n.startswith("studies/") for n in names)


def test_install_leaves_numba_alone_if_its_caching_internals_differ(monkeypatch, tmp_path):
    from numba.core import caching

    classes = list(caching.CacheImpl._locator_classes)
    for name in ("InTreeCacheLocator", "_InTreeCacheLocator"):
        monkeypatch.delattr(caching, name, raising=False)
    assert _numba_cache.install(tmp_path) is False
    assert caching.CacheImpl._locator_classes == classes
    assert str(tmp_path.resolve()) not in _numba_cache._roots


def test_the_import_scan_finds_what_the_syntax_tree_says_each_module_imports() -> None:
    """The stamp's import scan (a regular expression over column-0 relative imports, cheap at
    import time) against Python's own parser: for every module of the package, the package
    files its module-level code imports (not under ``if TYPE_CHECKING:``, not in a function)."""
    import ast

    root = _numba_cache.PACKAGE_ROOT

    def by_syntax_tree(path: Path) -> set[Path]:
        parts = list(path.relative_to(root).with_suffix("").parts)
        found = set()
        stack = list(ast.parse(path.read_bytes()).body)
        while stack:
            node = stack.pop()
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                stack += node.orelse
                continue
            if isinstance(node, ast.Try | ast.If | ast.With):
                stack += node.body + getattr(node, "orelse", []) + getattr(node, "finalbody", [])
                for h in getattr(node, "handlers", []):
                    stack += h.body
            if not isinstance(node, ast.ImportFrom) or node.level == 0:
                continue
            module = parts[: len(parts) - node.level] + (
                node.module.split(".") if node.module else []
            )
            for name in [module] + [module + [a.name] for a in node.names]:
                for cand in (root.joinpath(*name).with_suffix(".py"),
                             root.joinpath(*name, "__init__.py")):  # fmt: skip
                    if name and cand.is_file():
                        found.add(cand)
        return found

    for path in sorted(root.rglob("*.py")):
        assert set(_numba_cache._package_imports(path, root)) == by_syntax_tree(path), path


KERNEL_SOURCES = {"conventions.py"}
"""What a kernel's template reads besides ``compiled/`` (its cache key covers these only)."""


def _relative(files) -> set[str]:
    return {p.relative_to(_numba_cache.PACKAGE_ROOT).as_posix() for p in files}


def test_the_kernel_templates_closure_is_the_compiled_code_only() -> None:
    """GIVEN the kernel's template modules THEN their import closure (what the kernel's key
    hashes) is ``compiled/`` and ``conventions.py``: no parameter module, no validation or
    error messages, no scenario loader; the compiled package reads nothing of the package but
    itself and the conventions, and mirrors the reference model file for file."""
    from rotorsmc.kernel_variants import TEMPLATE_MODULES

    names = set()
    for module in TEMPLATE_MODULES:
        names |= _relative(_numba_cache.closure_files(module.__file__))
    assert {n for n in names if not n.startswith("compiled/")} == KERNEL_SOURCES
    for module in ("vehicle.py", "controllers.py", "architecture.py", "reference.py",
                   "disturbance.py", "tabulated.py", "metrics.py", "rotors/allocation.py",
                   "rotors/config.py", "rotors/geometry.py", "errors.py", "validation.py",
                   "scenario.py", "results.py", "integrator.py"):  # fmt: skip
        assert module not in names, module
    compiled = sorted((_numba_cache.PACKAGE_ROOT / "compiled").glob("*.py"))
    mirrored = {f.name for f in (_numba_cache.PACKAGE_ROOT / "reference_model").glob("*.py")}
    assert {f.name for f in compiled} >= (mirrored - {"__init__.py"}) | {"layout.py"}
    for f in compiled:
        closure = _relative(_numba_cache.closure_files(str(f)))
        assert all(n.startswith("compiled/") or n == "conventions.py" for n in closure), f.name


KEY_SCRIPT = """
import rotorsmc
from rotorsmc.kernel_variants import composition_of, kernel_key
print(rotorsmc.__file__)
print(kernel_key(composition_of(rotorsmc.paper_scenario("pd"), "specialised")))
"""


def test_editing_a_message_in_a_parameter_module_keeps_the_kernel_key(tmp_path: Path) -> None:
    """GIVEN a copy of the package WHEN an error message in ``vehicle.py`` (and the text of
    ``errors.py``, ``validation.py`` and ``scenario.py``) is edited THEN a fresh process gives
    the paper PD kernel the same key (nothing recompiles); an edit of ``compiled/laws.py``
    gives it another."""
    import shutil

    pkg = tmp_path / "rotorsmc"
    shutil.copytree(_numba_cache.PACKAGE_ROOT, pkg, ignore=shutil.ignore_patterns("__pycache__"))

    def key() -> str:
        env = {**os.environ, "PYTHONPATH": str(tmp_path)}
        out = subprocess.run(
            [sys.executable, "-c", KEY_SCRIPT],
            capture_output=True,
            text=True,
            env=env,
            cwd=tmp_path,
            check=True,
        )
        file, digest = out.stdout.split()
        assert Path(file).resolve().parent == pkg.resolve()  # the copy, not the installed one
        return digest

    before = key()
    vehicle = pkg / "vehicle.py"
    text = vehicle.read_text(encoding="utf-8")
    assert text.count('"must be > 0 kg"') == 1
    vehicle.write_text(text.replace('"must be > 0 kg"', '"must be positive, in kg"'))
    for name in ("errors.py", "validation.py", "scenario.py"):
        path = pkg / name
        path.write_text(path.read_text(encoding="utf-8") + "\n# an edit\n", encoding="utf-8")
    assert key() == before
    laws = pkg / "compiled" / "laws.py"
    laws.write_text(laws.read_text(encoding="utf-8") + "\n# an edit\n", encoding="utf-8")
    assert key() != before
