"""The controller-preset registry of rotorsmc.scenario: names -> factories of a scenario.

``pd``, ``ismc``, ``rc`` and ``rc-paper`` are registered by scenario.py, ``rc-designed`` by
design/preset.py (imported by ``import rotorsmc``); users may register their own.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import pytest

import rotorsmc
from rotorsmc import scenario as scenario_mod
from rotorsmc.controllers import ISMC, PD, RobustController
from rotorsmc.errors import ConfigError
from rotorsmc.scenario import (
    CONTROLLER_NAMES,
    Scenario,
    controller_from_name,
    register_controller_preset,
    scenario_from_dict,
)

BUILT_IN = ["pd", "ismc", "rc", "rc-paper", "rc-designed"]
SOFT_GAINS = {"z": (1.0, 0.5), "phi": (1.0, 0.5), "theta": (1.0, 0.5), "psi": (1.0, 0.5)}


@pytest.fixture
def registry():
    """The registry, restored after the test."""
    saved = dict(scenario_mod._CONTROLLER_PRESETS)
    yield scenario_mod._CONTROLLER_PRESETS
    scenario_mod._CONTROLLER_PRESETS.clear()
    scenario_mod._CONTROLLER_PRESETS.update(saved)


def test_the_built_in_presets_are_registered_in_order():
    assert list(CONTROLLER_NAMES) == BUILT_IN
    assert isinstance(controller_from_name("pd"), PD)
    assert isinstance(controller_from_name("ismc"), ISMC)
    assert controller_from_name("rc") == RobustController.paper()
    assert controller_from_name("rc-paper") == RobustController.paper()


def test_an_unknown_name_keeps_its_message():
    with pytest.raises(ConfigError) as err:
        controller_from_name("lqr")
    assert str(err.value) == (
        "controller = 'lqr': unknown controller; valid: "
        "['pd', 'ismc', 'rc', 'rc-paper', 'rc-designed']"
    )
    with pytest.raises(ConfigError, match="unknown controller"):
        Scenario().with_controller(["pd"])  # unhashable: still a ConfigError


def test_a_registered_preset_flies_by_name(registry):
    seen = []

    def soft_pd(scenario: Scenario) -> PD:
        seen.append(scenario.name)
        return PD(SOFT_GAINS)

    register_controller_preset("pd-soft", soft_pd)
    assert "pd-soft" in CONTROLLER_NAMES  # the live view sees it
    sc = rotorsmc.paper_scenario("pd-soft")
    assert sc.controller == PD(SOFT_GAINS)
    assert seen == ["paper"]
    assert Scenario().with_controller("pd-soft").controller == sc.controller
    assert "pd-soft" in str(pytest.raises(ConfigError, controller_from_name, "nope").value)


def test_registration_is_checked(registry):
    register_controller_preset("mine", lambda sc: PD())
    with pytest.raises(ConfigError, match="already registered"):
        register_controller_preset("mine", lambda sc: ISMC())
    with pytest.raises(ConfigError, match="already registered"):
        register_controller_preset("pd", lambda sc: ISMC())
    register_controller_preset("mine", lambda sc: ISMC(), replace=True)
    assert isinstance(controller_from_name("mine"), ISMC)
    # the same function again (e.g. a module reloaded) is not a conflict; importing the design
    # pipeline put its designed_rc in place of the stand-in (rotorsmc.design.preset)
    import rotorsmc.design.pipeline

    assert (
        rotorsmc.scenario._CONTROLLER_PRESETS["rc-designed"] is rotorsmc.design.pipeline.designed_rc
    )
    register_controller_preset("rc-designed", rotorsmc.design.pipeline.designed_rc)
    for bad in ("", " pd", None, 3):
        with pytest.raises(ConfigError, match="controller preset"):
            register_controller_preset(bad, lambda sc: PD())
    with pytest.raises(ConfigError, match="callable"):
        register_controller_preset("x", PD())
    register_controller_preset("not-a-controller", lambda sc: "pd")
    with pytest.raises(ConfigError, match="not a rotorsmc Controller"):
        controller_from_name("not-a-controller")


def test_the_designed_preset_of_a_scenario_file_is_looked_up(registry):
    """``[controller] kind = "rc", preset = "designed"`` asks the registry for rc-designed."""
    calls = []

    def fake_design(scenario: Scenario) -> RobustController:
        calls.append(scenario.duration)
        paper = RobustController.paper()
        return dataclasses.replace(paper, preset="designed")

    registry["rc-designed"] = fake_design
    sc = scenario_from_dict(
        {"simulation": {"duration": 2.0}, "controller": {"kind": "rc", "preset": "designed"}}
    )
    assert calls == [2.0]
    assert sc.controller.subsystems == RobustController.paper().subsystems
    assert sc.controller.preset == "designed"

    registry["rc-designed"] = lambda scenario: PD()
    with pytest.raises(ConfigError, match="must build an RC"):
        scenario_from_dict({"controller": {"kind": "rc", "preset": "designed"}})


def test_import_rotorsmc_leaves_the_design_pipeline_until_rc_designed_is_asked_for():
    # GIVEN a fresh process WHEN rotorsmc is imported THEN neither the design pipeline nor
    # scipy.linalg is loaded, rc-designed is a known preset, and asking for it designs the RC
    code = (
        "import sys, rotorsmc\n"
        "from rotorsmc.scenario import CONTROLLER_NAMES\n"
        "print('rotorsmc.design.pipeline' in sys.modules, 'scipy.linalg' in sys.modules,"
        " list(CONTROLLER_NAMES))\n"
        "c = rotorsmc.paper_scenario('rc-designed').controller\n"
        "print(type(c).__name__, 'rotorsmc.design.pipeline' in sys.modules,"
        " list(CONTROLLER_NAMES))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    names = ["pd", "ismc", "rc", "rc-paper", "rc-designed"]
    assert proc.stdout.splitlines() == [
        f"False False {names}",
        f"RobustController True {names}",
    ]
