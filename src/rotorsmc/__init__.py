"""rotorsmc: robust flight control of multirotor aircraft.

Dynamic sliding-mode control with a PID surface (the paper's RC), integral sliding mode and PD
control of a hexarotor, with attractive-ellipsoid design, a compiled fixed-step simulator,
metrics, the paper's study, batches and sweeps.
"""

from .errors import ConfigError, DesignError, RotorsmcError, SimulationError
from .scenario import Scenario, load_scenario, paper_scenario
from .simulation import SimulationResult, simulate
from .vehicle import Vehicle

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "DesignError",
    "RotorsmcError",
    "Scenario",
    "SimulationError",
    "SimulationResult",
    "Vehicle",
    "load_scenario",
    "paper_scenario",
    "simulate",
]
