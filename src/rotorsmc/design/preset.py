"""The ``rc-designed`` controller preset, registered without loading the design pipeline.

``import rotorsmc`` imports this module: the preset is known to every loader, the CLI and the
sweeps at once, while :mod:`rotorsmc.design.pipeline` (scipy.linalg, ~0.2 s; cvxpy is later still)
is imported the first time the preset is asked for. That import replaces this stand-in by
:func:`rotorsmc.design.pipeline.designed_rc`, in the same place of the registry.
"""

from __future__ import annotations

from ..controllers import Controller
from ..scenario import Scenario, register_controller_preset


def designed_rc_preset(scenario: Scenario) -> Controller:
    """The RC designed for ``scenario`` (:func:`rotorsmc.design.pipeline.designed_rc`)."""
    from .pipeline import designed_rc

    return designed_rc(scenario)


register_controller_preset("rc-designed", designed_rc_preset)
