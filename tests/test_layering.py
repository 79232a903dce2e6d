"""Layering: the package's modules import one another without cycles, the command handlers live
in the CLI module, and the old module names still import."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

import rotorsmc

PKG = Path(rotorsmc.__file__).resolve().parent

KNOWN_BACK_EDGE = ("rotorsmc.scenario", "rotorsmc.rc_design")
"""``scenario.controller_from_name`` designs the ``rc-designed`` preset, while the design
pipeline needs scenarios and the simulator: the one import that still closes a cycle."""


def _modules() -> dict[str, tuple[Path, bool]]:
    out = {}
    for f in PKG.rglob("*.py"):
        parts = list(f.relative_to(PKG).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        out[".".join(["rotorsmc", *(parts[:-1] if is_pkg else parts)])] = (f, is_pkg)
    return out


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports, at any level of the file (function-level
    imports included, ``if TYPE_CHECKING:`` blocks left out)."""
    mods = _modules()
    graph: dict[str, set[str]] = {}
    for name, (path, is_pkg) in mods.items():
        tree = ast.parse(path.read_text())
        typing_only = {
            id(sub)
            for node in ast.walk(tree)
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
            for sub in ast.walk(node)
        }
        base = name.split(".") if is_pkg else name.split(".")[:-1]
        out = set()
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    up = base[: len(base) - (node.level - 1)]
                    target = ".".join(up + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                for alias in node.names:
                    sub = f"{target}.{alias.name}"
                    out.add(sub if sub in mods else target)
            elif isinstance(node, ast.Import):
                out.update(a.name for a in node.names)
        graph[name] = {m for m in out if m in mods and m != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle_but_the_known_one():
    graph = import_graph()
    graph[KNOWN_BACK_EDGE[0]].discard(KNOWN_BACK_EDGE[1])
    assert cycles(graph) == []


@pytest.mark.xfail(strict=True, reason="scenario imports rc_design for the rc-designed preset")
def test_no_import_cycle():
    assert cycles(import_graph()) == []


def test_command_handlers_live_in_the_cli_module():
    """No library module takes an argparse namespace: every ``args`` parameter is in cli.py."""
    for name, (path, _) in _modules().items():
        if name == "rotorsmc.cli":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                params = [a.arg for a in node.args.args + node.args.kwonlyargs]
                assert "args" not in params, f"{name}.{node.name} takes args"


@pytest.mark.parametrize(
    ("old", "new", "names"),
    [
        ("rotorsmc.presets", "rotorsmc.rc_design", ["design_rc", "designed_rc", "DesignOptions"]),
        ("rotorsmc.study", "rotorsmc.studies.paper_study", ["run_study", "StudyResult"]),
        ("rotorsmc.study", "rotorsmc.studies.claims", ["evaluate_claims", "Claim", "Outcome"]),
        ("rotorsmc.sweep", "rotorsmc.studies.sweep_run", ["run_sweep", "run_chunk"]),
        ("rotorsmc.sweep", "rotorsmc.studies.sweep_spec", ["load_sweep", "SweepSpec"]),
        ("rotorsmc.sweep", "rotorsmc.studies.sweep_expand", ["expand", "build_scenario"]),
    ],
)
def test_old_module_names_re_export_the_new_homes(old, new, names):
    old_mod, new_mod = importlib.import_module(old), importlib.import_module(new)
    for n in names:
        assert getattr(old_mod, n) is getattr(new_mod, n), n
    assert set(getattr(old_mod, "__all__", [])) <= set(dir(old_mod))
