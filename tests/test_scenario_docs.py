"""docs/scenarios.md, the file-format schema and the loaders agree, and cannot drift apart.

The document is generated from :mod:`rotorsmc.schema`; these tests regenerate it, load every
example, check every documented default against what the loader builds without the key, check
that the loaders accept exactly the documented keys (an unknown key's message lists them) and
that every error names the field by its path as written in the file.
"""

from __future__ import annotations

import copy
import dataclasses
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from rotorsmc.controllers import CONTROLLER_KINDS, SWITCHING
from rotorsmc.conventions import CHANNELS, STATE_NAMES
from rotorsmc.design.options import DesignOptions
from rotorsmc.disturbance import RANDOM_READINGS, TERM_TYPES
from rotorsmc.errors import ConfigError
from rotorsmc.reference import REFERENCES
from rotorsmc.rotors.config import _FAILURE_KEYS, _ROTOR_KEYS, rotor_config_from_dict
from rotorsmc.scenario import CONTROLLER_NAMES, scenario_from_dict
from rotorsmc.scenario_docs import render, scenario_schema, sweep_schema
from rotorsmc.schema import REQUIRED, TYPES, _toml
from rotorsmc.studies.sweep.spec import (
    GAIN_PARAMETERS,
    GRID_ONLY_AXES,
    METRIC_NAMES,
    NUMERIC_AXES,
    SIMULATION_KEYS,
    SUBSYSTEM_GROUPS,
    SWEEP_KEYS,
    axis_kind,
    sweep_from_dict,
    valid_axis_names,
)

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "scenarios.md"
SCENARIO = scenario_schema()
SWEEP = sweep_schema()


def _id(s) -> str:
    return f"{s.path or 'top'}{'=' + s.variant if s.variant else ''}"


def _load(schema, doc: dict):
    return scenario_from_dict(doc) if schema is SCENARIO else sweep_from_dict(doc)


def _outcome(schema, doc: dict):
    """What loading ``doc`` gives: the object, or the error's text."""
    try:
        return _load(schema, doc)
    except ConfigError as exc:
        return f"ConfigError: {exc}"


def _table_at(doc: dict, section) -> tuple[dict, str]:
    """The table of ``section`` in its example ``doc``, and its path in messages."""
    if not section.path:
        return doc, ""
    node: object = doc
    at = []
    for part in section.path.split("."):
        if part.startswith("<") and part.endswith(">"):  # <s>, <sensor>
            part = next(iter(node))
        node = node[part]
        at.append(part)
        if isinstance(node, list):  # an array of tables: its first table
            node = node[0]
            at[-1] += "[0]"
    return node, ".".join(at)


def _as_written(key):
    """The key's default as the document writes it, read back as TOML."""
    return tomllib.loads(f"v = {_toml(key.default)}")["v"]


ALL = [(SCENARIO, s) for s in SCENARIO.sections] + [(SWEEP, s) for s in SWEEP.sections]
IDS = [f"{schema.file}:{_id(s)}" for schema, s in ALL]


# ------------------------------------------------------------------------------- the document


def test_the_doc_is_generated_from_the_schema():
    assert DOC.read_text() == render(), (
        "docs/scenarios.md is stale: run `python -m rotorsmc.scenario_docs > docs/scenarios.md`"
    )


def test_the_generator_runs_as_a_module():
    proc = subprocess.run(
        [sys.executable, "-m", "rotorsmc.scenario_docs"], capture_output=True, text=True, check=True
    )
    assert proc.stdout == render()
    assert "Warning" not in proc.stderr


def test_the_doc_names_every_section_key_and_axis():
    text = DOC.read_text()
    for _schema, s in ALL:
        assert s.doc and s.example, _id(s)
        for k in s.keys:
            assert f"| `{k.name}` |" in text, (_id(s), k.name)
    for a in SWEEP.axes:
        assert f"| `{a.pattern}` |" in text


@pytest.mark.parametrize(("schema", "section"), ALL, ids=IDS)
def test_every_key_has_a_type_and_a_description(schema, section):
    for k in section.keys:
        assert k.type in TYPES, (k.name, k.type)
        assert k.doc, k.name
        if k.default is REQUIRED:
            assert not k.default_text, k.name


# ------------------------------------------------------------------- the schema and the code


def _init_fields(cls) -> set[str]:
    return {f.name for f in dataclasses.fields(cls) if f.init and not f.name.startswith("_")}


def test_dataclass_sections_have_exactly_the_fields_as_keys():
    from rotorsmc.controllers import ISMC

    checked = 0
    for _schema, s in ALL:
        if s.source is None:
            continue
        expected = _init_fields(s.source)
        if s.source is ISMC:  # the file's `gains` is the ISMC's PD part
            expected = (expected - {"pd"}) | {"gains"}
        assert set(s.names) == expected, _id(s)
        checked += 1
    assert checked >= 15


def test_key_lists_and_choices_match_the_registries():
    from rotorsmc.architecture import ANGLE_RATE_REFERENCES, VIRTUAL_THRUSTS
    from rotorsmc.controllers import LAWS
    from rotorsmc.integrator import INTEGRATOR_ALIASES, INTEGRATORS
    from rotorsmc.rotors.config import LAYOUTS, PRIORITIES
    from rotorsmc.vehicle import PLANT_MODELS

    choices = lambda path, key, variant="": SCENARIO.section(path, variant).key(key).choices  # noqa: E731
    # every registry, plus a user's plug-in (docs/extending.md)
    assert choices("reference", "kind") == (*REFERENCES, "plugin")
    assert set(SCENARIO.variants("reference")) == {*REFERENCES, "plugin"}
    assert choices("disturbances.terms", "type") == (*TERM_TYPES, "plugin")
    assert set(SCENARIO.variants("disturbances.terms")) == {*TERM_TYPES, "plugin"}
    assert choices("controller", "kind") == (*CONTROLLER_KINDS, "plugin")
    assert set(SCENARIO.variants("controller")) == {*CONTROLLER_KINDS, "plugin"}
    for t, cls in (*TERM_TYPES.items(), ("plugin", None)):
        if cls is not None and cls.own_rows:  # a dryden term: its channels are fixed
            keys = {k.name for k in SCENARIO.section("disturbances.terms", t).keys}
            assert not keys & {"channel", "unit"}, t
            continue
        assert choices("disturbances.terms", "channel", t) == CHANNELS
    assert choices("disturbances", "random_reading") == RANDOM_READINGS
    assert set(choices("simulation", "integrator")) == set(INTEGRATORS) | set(INTEGRATOR_ALIASES)
    assert choices("vehicle", "model") == PLANT_MODELS
    assert choices("architecture", "angle_rate_reference") == ANGLE_RATE_REFERENCES
    assert choices("architecture", "virtual_thrust") == VIRTUAL_THRUSTS
    assert choices("controller", "law", "rc") == LAWS
    assert choices("controller", "switching", "ismc") == tuple(SWITCHING)
    assert choices("rotors", "layout") == LAYOUTS
    assert choices("rotors", "priority") == tuple(PRIORITIES)
    assert SCENARIO.section("initial_state").names == STATE_NAMES
    assert SCENARIO.section("rotors").names == _ROTOR_KEYS
    assert SCENARIO.section("rotors.failure").names == _FAILURE_KEYS
    assert SWEEP.section("").names == SWEEP_KEYS
    assert SWEEP.section("simulation").names == SIMULATION_KEYS
    assert SWEEP.section("summary").key("metrics").choices == METRIC_NAMES
    tables = {k.name for k in SCENARIO.section("").keys if k.type == "table"}
    assert tables == {s.path for s in SCENARIO.sections if s.path and "." not in s.path}


def test_the_axes_are_exactly_those_a_sweep_accepts():
    documented = [n for a in SWEEP.axes for n in a.names]
    assert len(documented) == len(set(documented))
    for name in documented:
        assert axis_kind(name), name
    expected = {*GRID_ONLY_AXES, *NUMERIC_AXES}
    expected |= {f"initial_offset.{s}" for s in STATE_NAMES}
    expected |= {
        f"{kind}.{p}_{g}"
        for kind, params in GAIN_PARAMETERS.items()
        for p in params
        for g in SUBSYSTEM_GROUPS
    }
    assert set(documented) == expected
    for near_miss in ("pd.kq_z", "rc.K1_w", "initial_offset.w", "mass"):
        assert not axis_kind(near_miss)
    patterns = " ".join(valid_axis_names())
    for a in SWEEP.axes:
        assert a.doc and a.grid and a.random
        head = a.pattern.split(".")[0]
        assert head in patterns
    assert "controller" in documented
    listed = re.findall(r"`([^`]+)`", SWEEP.axes[0].grid)
    assert listed == ["pd", "ismc", "rc", "rc-paper", "rc-designed"]
    assert set(listed) <= set(CONTROLLER_NAMES)


def test_the_other_loaders_list_the_documented_keys():
    with pytest.raises(ConfigError) as err:
        rotor_config_from_dict({"no_such_key": 1})
    assert err.value.reason == f"unknown key; valid keys: {', '.join(_ROTOR_KEYS)}"
    with pytest.raises(ConfigError) as err:
        rotor_config_from_dict({"failure": {"no_such_key": 1}})
    assert err.value.reason == f"unknown key; valid keys: {', '.join(_FAILURE_KEYS)}"
    with pytest.raises(ConfigError) as err:
        DesignOptions.from_dict({"no_such_key": 1})
    names = SCENARIO.section("design").names
    assert err.value.reason == f"unknown key; valid keys: {', '.join(names)}"


# ------------------------------------------------------------------------- the loaders


@pytest.mark.parametrize(("schema", "section"), ALL, ids=IDS)
def test_every_example_loads(schema, section):
    doc = tomllib.loads(section.example)
    _load(schema, doc)
    table, _ = _table_at(doc, section)
    subsections = {s.path for _, s in ALL}
    for k in section.keys:
        own = f"{section.path}.{k.name}" if section.path else k.name
        if k.name == "<axis>" or own in subsections:
            continue
        if k.name not in table:  # then its default is checked below
            assert not (k.required or k.default_text or k.default is None), (_id(section), k)


@pytest.mark.parametrize(("schema", "section"), ALL, ids=IDS)
def test_every_default_is_what_the_loader_uses_without_the_key(schema, section):
    base = tomllib.loads(section.example)
    for k in section.keys:
        if k.required or k.default_text or k.default is None or k.name == "<axis>":
            continue
        doc = copy.deepcopy(base)
        table, _ = _table_at(doc, section)
        if k.name == section.dispatch:
            table.clear()
        table.pop(k.name, None)
        without = _outcome(schema, doc)
        table[k.name] = _as_written(k)
        assert _outcome(schema, doc) == without, (_id(section), k.name)
        assert not isinstance(without, str), (_id(section), k.name, without)


@pytest.mark.parametrize(("schema", "section"), ALL, ids=IDS)
def test_an_unknown_key_is_refused_listing_exactly_the_documented_keys(schema, section):
    if section.path in ("grid", "random"):  # their keys are axes: see docs/sweeps tests
        return
    doc = tomllib.loads(section.example)
    table, at = _table_at(doc, section)
    table["no_such_key"] = 1
    with pytest.raises(ConfigError) as err:
        _load(schema, doc)
    assert err.value.field == (f"{at}.no_such_key" if at else "no_such_key")
    variant = section.variant
    if section.dispatch and not variant:  # a base section: the example names a variant
        variant = schema.variant(
            section.path, {k: v for k, v in table.items() if k != "no_such_key"}
        )
    names = schema.keys(section.path, variant)
    assert err.value.reason == f"unknown key; valid keys: {', '.join(k.name for k in names)}"


_WRONG = {
    "number": "one",
    "integer": 1.5,
    "string": 5,
    "boolean": "yes",
    "table": "one",
    "number or table": "one",
    "array of tables": "one",
    "list of numbers": ["one"],
    "number or list of numbers": "one",
    "list of integers": [1.5],
    "list of strings": [5],
    "list": "one",
}


@pytest.mark.parametrize(("schema", "section"), ALL, ids=IDS)
def test_a_wrong_type_is_refused_naming_the_key_as_written(schema, section):
    for k in section.keys:
        if k.name == "<axis>":
            continue
        doc = tomllib.loads(section.example)
        table, at = _table_at(doc, section)
        table[k.name] = _WRONG[k.type]
        with pytest.raises(ConfigError) as err:
            _load(schema, doc)
        field = f"{at}.{k.name}" if at else k.name
        assert err.value.field in (field, f"{field}[0]"), (err.value.field, field)


CUSTOM = '[rotors]\nlayout = "custom"\n'
RC = '[controller]\nkind = "rc"\n'
FIELD_PATHS = [
    # disturbance terms: was disturbance.<key>
    (
        '[[disturbances.terms]]\ntype = "constant"\nchannel = "accel_x"\nvalue = 1.0\n'
        '[[disturbances.terms]]\ntype = "cosine"\nchannel = "accel_w"\namplitude = 1.0\n'
        "angular_frequency = 1.0\n",
        "disturbances.terms[1].channel",
    ),
    (
        '[[disturbances.terms]]\ntype = "sawtooth"\nchannel = "accel_x"\namplitude = 1.0\n'
        "frequency = -1.0\n",
        "disturbances.terms[0].frequency",
    ),
    (
        '[[disturbances.terms]]\ntype = "pulse"\nchannel = "accel_x"\nvalue = 1.0\n'
        "start = 3.0\nstop = 1.0\n",
        "disturbances.terms[0].stop",
    ),
    (
        '[[disturbances.terms]]\ntype = "cosine"\nchannel = "accel_x"\n',
        "disturbances.terms[0].amplitude",
    ),
    ('[[disturbances.terms]]\nchannel = "accel_x"\n', "disturbances.terms[0].type"),
    # RC subsystems: was controller.<key>
    (f"{RC}[controller.subsystems.phi]\nK1 = -1.0\n", "controller.subsystems.phi.K1"),
    (f"{RC}[controller.subsystems.z]\nT = [0.0, 1.0]\n", "controller.subsystems.z.T"),
    (f'{RC}[controller.subsystems.z]\nT = [1.0, "a"]\n', "controller.subsystems.z.T[1]"),
    (f"{RC}[controller.subsystems.psi]\nrho = -1.0\n", "controller.subsystems.psi.rho"),
    # rotors: was the bare RotorGeometry / RotorFailure field
    ("[rotors]\nmax_thrust = -1.0\n", "rotors.max_thrust"),
    ("[rotors]\nmin_thrust = -1.0\n", "rotors.min_thrust"),
    ("[rotors]\ndrag_to_thrust = 0.0\n", "rotors.drag_to_thrust"),
    ("[rotors]\nmotor_time_constant = -1.0\n", "rotors.motor_time_constant"),
    ("[rotors]\nmax_thrust_rate = 0.0\n", "rotors.max_thrust_rate"),
    ("[rotors]\narm_length = -1.0\n", "rotors.arm_length"),
    (f"{CUSTOM}angles_deg = [0.0, 120.0, 240.0]\n", "rotors.angles_deg"),
    (f"{CUSTOM}angles_deg = [0.0, 90.0, 180.0, 270.0]\nspins = [1, 1, 1, 1]\n", "rotors.spins"),
    (f"{CUSTOM}angles_deg = [0.0, 90.0, 180.0, 270.0]\nspins = [1, -1]\n", "rotors.spins"),
    ("[rotors.failure]\nrotor = 1\ntime = -1.0\n", "rotors.failure.time"),
    (
        "[rotors.failure]\nrotor = 1\nremaining_fraction = 1.0\n",
        "rotors.failure.remaining_fraction",
    ),
    # already the file's paths
    ('[controller]\nkind = "pd"\ngains = { z = [1.0, 1.0] }\n', "controller.gains.phi"),
    ('[reference]\nkind = "hover"\nposition = [0.0, 0.0]\n', "reference.position"),
    ("[design]\npole_bound = { thet = 2.0 }\n", "design.pole_bound.thet"),
]


@pytest.mark.parametrize(("text", "field"), FIELD_PATHS, ids=[f for _, f in FIELD_PATHS])
def test_errors_name_the_field_by_its_path_in_the_file(text, field):
    with pytest.raises(ConfigError) as err:
        scenario_from_dict(tomllib.loads(text))
    assert err.value.field == field


def test_every_error_path_in_the_messages_is_a_documented_key_path():
    """Every field FIELD_PATHS names is <section>.<key> of a documented section and key."""
    paths = {s.path: s for s in SCENARIO.sections}
    for _, field in FIELD_PATHS:
        parts = re.sub(r"\[\d+\]", "", field).split(".")
        if parts[:2] == ["controller", "subsystems"] and len(parts) > 3:
            parts = ["controller", "subsystems", "<s>", parts[3]]
        elif parts[:2] == ["controller", "gains"]:
            parts = parts[:2]
        elif parts[0] == "sensing" and parts[1] in ("position", "velocity", "attitude", "rate"):
            parts = ["sensing", "<sensor>", *parts[2:]]
        elif parts[0] == "design" and len(parts) > 2:
            parts = parts[:2]
        path, key = ".".join(parts[:-1]), parts[-1]
        names = {k.name for s in SCENARIO.sections if s.path == path for k in s.keys}
        assert path in paths and key in names, field


# ------------------------------------------------------------------------------- README


def _readme_paragraph() -> str:
    text = (ROOT / "README.md").read_text()
    (para,) = [p for p in text.split("\n\n") if p.startswith("Scenarios are TOML files")]
    return " ".join(para.split())


def _listed(para: str, what: str, key: str) -> list[str]:
    (inside,) = re.findall(rf"the {what} \(([^)]*)\)", para)
    names = re.findall(r"`([^`]+)`", inside.split(f"`{key}`:", 1)[1])
    return names


def test_the_readme_lists_match_the_schema():
    para = _readme_paragraph()
    assert _listed(para, "reference", "kind") == list(
        SCENARIO.section("reference").key("kind").choices
    )
    assert _listed(para, "disturbances", "type") == list(
        SCENARIO.section("disturbances.terms").key("type").choices
    )
    assert _listed(para, "controller", "kind") == list(
        SCENARIO.section("controller").key("kind").choices
    )
    assert "docs/scenarios.md" in para
