"""Layering: the package's modules import one another without cycles, the command handlers live
in the CLI module, each name has one home (the module names of 0.1 and their re-exports are
gone), and the public names stay."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import rotorsmc

PKG = Path(rotorsmc.__file__).resolve().parent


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


def test_no_import_cycle():
    assert cycles(import_graph()) == []


def test_scenario_does_not_import_the_design_pipeline():
    """The ``rc-designed`` preset is registered by rotorsmc.design.preset (controller-preset
    registry), so scenario.py needs none of the design modules but the options it parses
    (``[design]``), not even inside a function."""
    graph = import_graph()
    design = {m for m in graph if m.startswith("rotorsmc.design.")} - {"rotorsmc.design.options"}
    assert "rotorsmc.design.pipeline" in design
    assert not graph["rotorsmc.scenario"] & design


def test_import_rotorsmc_leaves_cvxpy_alone():
    """``import rotorsmc`` registers ``rc-designed`` (a stand-in that imports the design pipeline
    on first use) without importing cvxpy: that happens when a design is solved."""
    code = (
        "import sys, rotorsmc\n"
        "assert 'rc-designed' in rotorsmc.scenario.CONTROLLER_NAMES\n"
        "assert 'cvxpy' not in sys.modules, 'cvxpy imported'"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_command_handlers_live_in_the_cli_module():
    """No library module takes an argparse namespace: every ``args`` parameter is in cli.py."""
    for name, (path, _) in _modules().items():
        if name == "rotorsmc.cli":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                params = [a.arg for a in node.args.args + node.args.kwonlyargs]
                assert "args" not in params, f"{name}.{node.name} takes args"


SUBPACKAGES = [
    "rotorsmc.design",
    "rotorsmc.linear",
    "rotorsmc.rotors",
    "rotorsmc.studies",
    "rotorsmc.studies.paper",
    "rotorsmc.studies.sweep",
    "rotorsmc.studies.robustness",
    "rotorsmc.studies.audit",
    "rotorsmc.studies.verify",
]


@pytest.mark.parametrize("package", SUBPACKAGES)
def test_a_subpackage_imports_none_of_its_modules(package):
    """A subpackage's ``__init__`` is its map (the docstring), not a second home of its names:
    importing it loads nothing (``import rotorsmc`` stays light; rotorsmc.design.preset does
    not drag in the design pipeline)."""
    path, is_pkg = _modules()[package]
    assert is_pkg
    assert import_graph()[package] == set()
    assert ast.get_docstring(ast.parse(path.read_text()))


REMOVED_MODULES = [
    # shims of 0.1 that only re-exported
    "rotorsmc.presets",
    "rotorsmc.study",
    "rotorsmc.sweep",
    "rotorsmc.trig",
    "rotorsmc.rotor_kernel",
    # moved into rotorsmc.design
    "rotorsmc.rc_design",
    "rotorsmc.rc_design_options",
    "rotorsmc.rc_design_report",
    "rotorsmc.ellipsoid_lmi",
    "rotorsmc.sliding_bounds",
    "rotorsmc.surface_filter",
    "rotorsmc.regular_form",
    "rotorsmc._matrices",
    "rotorsmc.designed_preset",
    "rotorsmc.certificate",
    "rotorsmc.certificate_signals",
    "rotorsmc.certificate_verdict",
    # moved into rotorsmc.linear and rotorsmc.rotors
    "rotorsmc.linear_rc",
    "rotorsmc.linear_sim",
    "rotorsmc.linearize",
    "rotorsmc.rotor_config",
    "rotorsmc.rotor_geometry",
    # moved into rotorsmc.studies.paper, .sweep, .audit, .verify
    "rotorsmc.studies.paper_study",
    "rotorsmc.studies.paper_report",
    "rotorsmc.studies.claims",
    "rotorsmc.studies.sensitivity",
    "rotorsmc.studies.study_setup",
    "rotorsmc.studies.sweep_spec",
    "rotorsmc.studies.sweep_expand",
    "rotorsmc.studies.sweep_run",
    "rotorsmc.studies.sweep_summary",
    "rotorsmc.studies.sweep_plots",
    "rotorsmc.studies.audit_space",
    "rotorsmc.studies.audit_score",
    "rotorsmc.studies.audit_run",
    "rotorsmc.studies.audit_report",
    "rotorsmc.studies.verify_flight",
    "rotorsmc.studies.verify_monte_carlo",
    "rotorsmc.studies.verify_plots",
    "rotorsmc.studies.verify_report",
    "rotorsmc.studies.verify_run",
]


@pytest.mark.parametrize("name", REMOVED_MODULES)
def test_the_module_names_of_0_1_no_longer_import(name):
    """CHANGELOG 0.2.0 lists each name's new home; a shim added back under an old name fails
    here."""
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module(name)
    assert not (PKG.parent / (name.replace(".", "/") + ".py")).exists()


@pytest.mark.parametrize(
    ("module", "names"),
    [
        ("rotorsmc.design", ["design_lmi", "check_lmi", "transformation_matrix", "surface_gains"]),
        ("rotorsmc.linear", ["LinearRC", "rc_law", "simulate_linear", "LinearDisturbance"]),
        ("rotorsmc.rotors", ["Allocator", "RotorGeometry", "hexa_x", "allocate"]),
        ("rotorsmc.design.pipeline", ["format_report", "REPORT_NOTES", "DEFAULT_POLE_BOUND"]),
        (
            "rotorsmc.vehicle",
            ["paper_plant_accel", "rigid_body_plant_accel", "PLANT_FUNCTIONS", "body_rates"],
        ),
        ("rotorsmc.vehicle", ["PAPER", "RIGID_BODY"]),
        ("rotorsmc.controllers", ["pd_law", "controller_law", "switch", "LAW_FLAGS", "PD_LAWS"]),
        ("rotorsmc.architecture", ["virtual_attitude_references", "atan"]),
        ("rotorsmc.reference", ["reference_eval", "table2_eval", "REFERENCE_FUNCTIONS", "segment"]),
        ("rotorsmc.reference", ["HELIX", "R_X", "R_DPSI"]),
        ("rotorsmc.disturbance", ["_term_value", "disturbance_eval", "TERM_FLAGS", "segment"]),
        ("rotorsmc.disturbance", ["ANCHOR_STEPS", "NONE"]),
        ("rotorsmc.tabulated", ["segment", "LINEAR", "ZOH", "HOLD", "ZERO", "ERROR"]),
        ("rotorsmc.metrics", ["accumulate_weighted", "accumulate_sample", "N_ROTORS_MAX"]),
        ("rotorsmc.integrator", ["MAX_STAGES"]),
        ("rotorsmc.results", ["STATUS_ATTITUDE", "STATUS_NONFINITE", "STATUS_POSITION"]),
        ("rotorsmc.rotors.allocation", ["motor_derivative", "rotor_health", "hexa_x"]),
    ],
)
def test_the_re_exports_of_0_1_are_gone(module, names):
    """A name lives in its home only (rotorsmc.compiled.* for the compiled code and the array
    layout; a design or study module for its own names); a parameter module keeps only the
    names it uses itself."""
    mod = importlib.import_module(module)
    assert [n for n in names if hasattr(mod, n)] == []


def test_the_public_names_stay():
    from rotorsmc.batch import simulate_batch
    from rotorsmc.linear.linearize import Linearization, OperatingPoint, linearize

    for name in rotorsmc.__all__:
        assert getattr(rotorsmc, name) is not None, name
    assert rotorsmc.linearize is linearize  # the function, not the module
    assert rotorsmc.Linearization is Linearization and rotorsmc.OperatingPoint is OperatingPoint
    assert callable(rotorsmc.simulate) and callable(simulate_batch)
    assert callable(rotorsmc.load_scenario) and callable(rotorsmc.paper_scenario)
    from rotorsmc.lti import StateSpaceController, SubsystemLTI
    from rotorsmc.plugins import FullStateController, SubsystemController

    assert rotorsmc.SubsystemController is SubsystemController
    assert rotorsmc.FullStateController is FullStateController
    assert issubclass(SubsystemLTI, SubsystemController)
    assert issubclass(StateSpaceController, FullStateController)


def test_the_cli_entry_point_and_the_version():
    pyproject = tomllib.loads((PKG.parents[1] / "pyproject.toml").read_text())
    target = pyproject["project"]["scripts"]["rotorsmc"]
    module, _, attr = target.partition(":")
    assert callable(getattr(importlib.import_module(module), attr))
    assert rotorsmc.__version__ == pyproject["project"]["version"] == "0.2.0"


def test_the_two_tabulated_kinds_keep_their_codes():
    """``reference.TABULATED`` and ``disturbance.TABULATED`` are two codes of one name; the
    layout spells them apart."""
    from rotorsmc import disturbance, reference
    from rotorsmc.compiled import layout

    assert reference.TABULATED == layout.REF_TABULATED == 6
    assert disturbance.TABULATED == layout.TERM_TABULATED == 7
