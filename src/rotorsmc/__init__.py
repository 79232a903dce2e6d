"""rotorsmc: robust flight control of multirotor aircraft.

Dynamic sliding-mode control with a PID surface (the paper's RC), integral sliding mode and PD
control of a hexarotor, with attractive-ellipsoid design, a compiled fixed-step simulator,
metrics, the paper's study, batches and sweeps.
"""

from . import _numba_cache

# Before any compiled function is defined: an edit anywhere in the package invalidates the
# cached kernels (they inline code from other modules; see _numba_cache).
_numba_cache.install()

from .errors import ConfigError, DesignError, RotorsmcError, SimulationError  # noqa: E402
from .linear.linearize import Linearization, OperatingPoint, linearize  # noqa: E402
from .plugins import FullStateController, SubsystemController  # noqa: E402
from .scenario import Scenario, load_scenario, paper_scenario  # noqa: E402
from .sensing import Sensing, Sensor, sensing_preset  # noqa: E402
from .simulation import SimulationResult, simulate  # noqa: E402
from .vehicle import Vehicle  # noqa: E402

__version__ = "0.2.0"

# Registers the "rc-designed" preset: a stand-in that imports the design pipeline
# (rotorsmc.design.pipeline, scipy) when it is first asked for.
from .design import preset as _designed_preset  # noqa: E402, F401

__all__ = [
    "ConfigError",
    "DesignError",
    "FullStateController",
    "Linearization",
    "OperatingPoint",
    "RotorsmcError",
    "Scenario",
    "Sensing",
    "Sensor",
    "SimulationError",
    "SimulationResult",
    "SubsystemController",
    "Vehicle",
    "linearize",
    "load_scenario",
    "paper_scenario",
    "sensing_preset",
    "simulate",
]
