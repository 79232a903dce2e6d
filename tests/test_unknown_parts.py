"""No silent fallthrough: a part neither backend knows is refused when the run is laid out.

Before, a Controller subclass with an unknown kind code flew as a zero-gain RC and was reported
"completed". Now a controller, reference or disturbance term of a class the backends were not
written for (subclasses included) is a ConfigError (a ValueError) naming it, and the CLI prints
that one line and exits 2.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from dataclasses import dataclass

import numpy as np
import pytest

import rotorsmc
from rotorsmc.controllers import PD, Controller
from rotorsmc.disturbance import Constant, Disturbances
from rotorsmc.reference import Hover, Reference


class UnknownController(Controller):
    kind = 7
    name = "unknown"

    def to_array(self, nominal):
        return np.zeros((4, 24))


@dataclass(frozen=True)
class UnknownReference(Reference):
    kind = 9

    def to_array(self):
        return np.zeros(12)


@dataclass(frozen=True)
class GainedPD(PD):
    """A subclass that changes nothing the kernel reads: still refused (it could)."""


@dataclass(frozen=True)
class UnknownTerm(Constant):
    pass


BAD_PARTS = {
    "controller": (dict(controller=UnknownController()), "controller = 'UnknownController'"),
    "pd-subclass": (dict(controller=GainedPD()), "controller = 'GainedPD'"),
    "reference": (dict(reference=UnknownReference()), "reference = 'UnknownReference'"),
    "term": (
        dict(disturbances=Disturbances((UnknownTerm("accel_x", 0.1),))),
        "disturbances.terms[0] = 'UnknownTerm'",
    ),
}


@pytest.mark.parametrize("backend", ["compiled", "reference"])
@pytest.mark.parametrize("case", sorted(BAD_PARTS))
def test_an_unknown_part_is_refused_before_it_runs(case, backend):
    changes, message = BAD_PARTS[case]
    scenario = rotorsmc.paper_scenario().replace(duration=1.0, **changes)
    with pytest.raises(ValueError, match="knows") as err:
        rotorsmc.simulate(scenario, backend=backend)
    assert str(err.value).startswith(message)
    assert "\n" not in str(err.value)


def test_known_parts_still_fly():
    sc = rotorsmc.paper_scenario().replace(duration=0.5, reference=Hover())
    assert rotorsmc.simulate(sc).status == "completed"


@pytest.mark.parametrize("case", ["controller", "reference", "term"])
def test_the_cli_gives_one_line_and_exit_2(case, tmp_path):
    script = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {str(__import__("pathlib").Path(__file__).parent)!r})
        import rotorsmc.cli, rotorsmc.scenario
        from test_unknown_parts import BAD_PARTS
        changes, _ = BAD_PARTS[{case!r}]
        real = rotorsmc.scenario.load_scenario
        rotorsmc.scenario.load_scenario = lambda p: real(p).replace(duration=1.0, **changes)
        out = {str(tmp_path)!r}
        sys.exit(rotorsmc.cli.main(["simulate", "scenarios/paper.toml", "--out", out]))
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "knows" in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "metrics.json").exists()
