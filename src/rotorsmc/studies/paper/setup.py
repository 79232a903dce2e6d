"""The paper study's setup: its controllers, and the paper scenario with the study's options.

The options are the random-torque reading (docs/paper-notes.md, R6, eq 49 and the text after
it), the disturbance seed, the duration and the actuators (ideal, realistic rotors, or those
rotors with one lost); :func:`study_scenario` applies them to ``scenarios/paper.toml``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ...disturbance import (
    RANDOM_READINGS,
    BandLimitedNoise,
    Disturbances,
    RandomHold,
    Sawtooth,
    paper_disturbances,
)
from ...errors import ConfigError
from ...scenario import Scenario, load_scenario, paper_scenario_path

DEFAULT_CONTROLLERS = ("pd", "ismc", "rc-paper", "rc-designed")
"""The study's controllers, by the labels used in every file."""

CONTROLLER_ALIASES = {"rc": "rc-paper"}
"""Other accepted names of a controller label."""

PAPER_ROW = {"pd": "pd", "ismc": "ismc", "rc-paper": "rc", "rc-designed": "rc"}
"""Row of :data:`rotorsmc.metrics.PAPER_TABLE3` each label is compared with."""

PAPER_DURATION = 100.0
"""Length of the paper's runs, s (Table 3 and the energies are over [0, 100] s)."""

ACTUATORS = ("ideal", "realistic", "rotor-failure")
FAILED_ROTOR, FAILURE_TIME = 0, 50.0
"""``--actuators rotor-failure``: rotor 1 (index 0) stops at 50 s; the allocator is told."""


def resolve_controllers(names: str | Sequence[str] | None) -> tuple[str, ...]:
    """Controller labels from a comma-separated string or a sequence (aliases resolved).

    Order is kept and repeats dropped; ``None`` gives :data:`DEFAULT_CONTROLLERS`.
    """
    if names is None:
        return DEFAULT_CONTROLLERS
    items = names.split(",") if isinstance(names, str) else list(names)
    out: list[str] = []
    for item in items:
        if not isinstance(item, str):
            raise ConfigError("controllers", item, "must be controller names")
        name = CONTROLLER_ALIASES.get(item.strip(), item.strip())
        if ":" in name or name.endswith(".py"):
            name = plugin_label(name)
        elif name not in DEFAULT_CONTROLLERS and name in _plugin_labels:
            pass  # a plug-in's label, registered by an earlier call
        elif name not in DEFAULT_CONTROLLERS:
            valid = list(DEFAULT_CONTROLLERS) + list(CONTROLLER_ALIASES)
            raise ConfigError("controllers", item, f"unknown controller; valid: {valid}")
        if name not in out:
            out.append(name)
    if not out:
        raise ConfigError("controllers", names, "must name at least one controller")
    return tuple(out)


_plugin_labels: dict[str, str] = {}
"""Label -> plug-in spec of the plug-in controllers a study was asked for."""


def plugin_label(spec: str) -> str:
    """The study label of the plug-in controller ``spec`` (``file.py:Name``): its class name,
    registered as a controller preset so that every part of the study can fly it by label."""
    from ...scenario import plugin_controller, register_controller_preset

    where, _, attr = spec.rpartition(":")
    if where.endswith(".py") and attr:
        spec = f"{Path(where).expanduser().resolve()}:{attr}"  # one file, however spelt
    controller = plugin_controller(spec)  # one line if it does not load or is not a plug-in
    label = controller.label
    if label in DEFAULT_CONTROLLERS or label in CONTROLLER_ALIASES:
        raise ConfigError("controllers", spec, f"a plug-in may not be named {label!r}")
    if _plugin_labels.get(label, spec) != spec:
        raise ConfigError("controllers", spec, f"another plug-in is already named {label!r}")
    _plugin_labels[label] = spec
    register_controller_preset(
        label, lambda scenario, spec=spec: plugin_controller(spec, scenario), replace=True
    )
    return label


def is_plugin_label(label: str) -> bool:
    """Whether ``label`` names a plug-in registered by :func:`plugin_label`."""
    return label in _plugin_labels


def plugin_spec(label: str) -> str | None:
    """The ``file.py:Name`` that :func:`plugin_label` registered as ``label`` (else None)."""
    return _plugin_labels.get(label)


def plugin_files(parts) -> list[str]:
    """The files defining the plug-ins among ``parts`` (controllers, and scenarios: their
    controller, reference, disturbance signals and estimator): what a Dask worker must import
    to unpickle them."""
    import sys

    from ...plugins import is_plugin, plugin_parts

    classes: list[type] = []
    for p in parts:
        if hasattr(p, "disturbances"):  # a scenario
            classes.extend(plugin_parts(p).classes())
        elif is_plugin(p):
            classes.append(type(p))
    files = []
    for cls in classes:
        path = getattr(sys.modules.get(cls.__module__), "__file__", None)
        if path and path not in files and not cls.__module__.startswith("rotorsmc."):
            files.append(path)
    return files


def paper_row(label: str) -> str | None:
    """Row of the paper's Table 3 a label is compared with (None for a plug-in)."""
    return PAPER_ROW.get(label)


def random_torque_reading(disturbances: Disturbances) -> str:
    """Which reading of the paper's random torque disturbance ``disturbances`` uses.

    One of :data:`rotorsmc.disturbance.RANDOM_READINGS`, ``"none"`` when no torque channel has
    a random term, or ``"custom"`` when the torque channels mix readings.
    """
    kinds = set()
    for t in disturbances.terms:
        if not t.channel.startswith("control_tau"):
            continue
        if isinstance(t, RandomHold):
            kinds.add("per_step" if t.frequency is None else "zoh")
        elif isinstance(t, BandLimitedNoise):
            kinds.add("band_limited")
    if not kinds:
        return "none"
    return kinds.pop() if len(kinds) == 1 else "custom"


def _bipolar_sawtooth(disturbances: Disturbances) -> bool:
    saws = [t for t in disturbances.terms if isinstance(t, Sawtooth)]
    return saws[0].bipolar if saws else True


def with_disturbance_reading(scenario: Scenario, reading: str) -> Scenario:
    """The scenario with the paper's disturbances under another random-torque ``reading``.

    Scale, seed and the sawtooth's polarity are kept. Only the paper's disturbance preset can be
    re-read this way.
    """
    d = scenario.disturbances
    if not d.label.startswith("paper"):
        raise ConfigError(
            "disturbances.preset",
            d.label,
            "the random-torque reading can only be changed on the paper's preset",
        )
    if reading == random_torque_reading(d):
        return scenario
    new = paper_disturbances(
        reading, bipolar_sawtooth=_bipolar_sawtooth(d), scale=d.scale, seed=d.seed
    )
    return scenario.replace(disturbances=new)


def _with_actuators(scenario: Scenario, actuators: str) -> Scenario:
    if actuators not in ACTUATORS:
        raise ConfigError("actuators", actuators, f"must be one of {list(ACTUATORS)}")
    if actuators == "ideal":
        return scenario.replace(rotors=None)
    from ...rotors.config import realistic_rotors
    from ...rotors.geometry import RotorFailure

    if actuators == "rotor-failure":
        failure = RotorFailure(FAILED_ROTOR, FAILURE_TIME, 0.0, allocator_informed=True)
        return scenario.replace(rotors=realistic_rotors(failure))
    return scenario.replace(rotors=realistic_rotors())


def actuator_text(scenario: Scenario) -> str:
    """``ideal``, ``realistic`` or ``realistic, rotor N fails at T s`` for reports."""
    if scenario.rotors is None:
        return "ideal"
    f = scenario.rotors.failure
    if f is None:
        return "realistic"
    told = "told" if f.allocator_informed else "not told"
    return (
        f"realistic, rotor {f.rotor + 1} at {100 * f.remaining_fraction:g} % thrust from "
        f"t = {f.time:g} s (allocator {told})"
    )


def study_controller(scenario: Scenario, label: str) -> Scenario:
    """``scenario`` flown by the study's controller ``label``.

    ``rc-paper`` keeps the law and switching of a scenario file's own RC when that RC has the
    paper's gains (``preset = "paper"``), so that a file giving another reading of eq 14
    (docs/paper-notes.md, C4) is flown as written; every other label is the preset.
    """
    from ...controllers import RobustController

    own = scenario.controller
    if label == "rc-paper" and isinstance(own, RobustController) and own.preset == "paper":
        return scenario.replace(
            controller=RobustController.paper(
                law=own.law, switching=own.switching, boundary_layer=own.boundary_layer
            )
        )
    return scenario.with_controller(label)


def study_scenario(
    *,
    scenario_path: str | Path | None = None,
    duration: float | None = None,
    disturbance_reading: str | None = None,
    seed: int | None = None,
    actuators: str = "ideal",
    sensing: str | None = None,
) -> Scenario:
    """The paper scenario (``scenarios/paper.toml``) with the study's options applied.

    Parameters
    ----------
    scenario_path
        Another scenario file to start from (default: the paper scenario), e.g. the
        ``best.toml`` of a reproduction audit.
    duration
        Simulated time, s (default: the file's 100 s). Must be a whole number of steps.
    disturbance_reading
        ``"zoh"``, ``"per_step"`` or ``"band_limited"`` (docs/paper-notes.md, R6; default: the
        file's).
    seed
        Disturbance seed (default: the file's).
    actuators
        ``"ideal"`` (the paper: the wrench is applied directly), ``"realistic"`` (hexa-X rotors
        with thrust limits and motor lag) or ``"rotor-failure"`` (realistic, and rotor 1 stops
        at 50 s; the allocator is told).
    sensing
        A sensing preset (``ideal``, ``mocap``, ``imu-gnss``: docs/sensing.md) the controllers
        fly under, its seed the file's ``sensing.seed`` (default: the file's sensing).
    """
    scenario = load_scenario(paper_scenario_path() if scenario_path is None else scenario_path)
    if duration is not None:
        if isinstance(duration, bool) or not isinstance(duration, (int, float)):
            raise ConfigError("duration", duration, "must be a number of seconds")
        scenario = scenario.replace(duration=float(duration))
    if disturbance_reading is not None:
        if disturbance_reading not in RANDOM_READINGS:
            raise ConfigError(
                "disturbance_reading",
                disturbance_reading,
                f"must be one of {list(RANDOM_READINGS)}",
            )
        scenario = with_disturbance_reading(scenario, disturbance_reading)
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ConfigError("seed", seed, "must be an integer >= 0")
        scenario = scenario.replace(
            disturbances=dataclasses.replace(scenario.disturbances, seed=int(seed))
        )
    if sensing is not None:
        from ...sensing import sensing_preset

        scenario = scenario.replace(sensing=sensing_preset(sensing, scenario.sensing.seed))
    return _with_actuators(scenario, actuators)
