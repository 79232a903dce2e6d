"""The paper's study (Section V), re-exported from its homes in :mod:`rotorsmc.studies`.

``run_study`` is :mod:`rotorsmc.studies.paper_study`; the setup, claims, sensitivity and report
content are in the sibling modules (the package docstring lists them). This module keeps the
names importable from ``rotorsmc.study`` for existing scripts.
"""

from .studies.claims import ENERGY_CLOSE_FRACTION, Claim, Outcome, evaluate_claims
from .studies.paper_report import (
    FIGURE_CAPTIONS,
    FIGURE_FILES,
    METRICS_CSV_COLUMNS,
    interpretation_items,
    metrics_csv_text,
    rc_parameters,
    table3_blocks,
)
from .studies.paper_study import StudyResult, run_study
from .studies.sensitivity import (
    SENSITIVITY_SEED_COUNT,
    SensitivityRow,
    run_sensitivity,
    sensitivity_blocks,
    sensitivity_findings,
)
from .studies.study_setup import (
    ACTUATORS,
    CONTROLLER_ALIASES,
    DEFAULT_CONTROLLERS,
    FAILED_ROTOR,
    FAILURE_TIME,
    PAPER_DURATION,
    PAPER_ROW,
    actuator_text,
    random_torque_reading,
    resolve_controllers,
    study_scenario,
    with_disturbance_reading,
)

__all__ = [
    "ACTUATORS",
    "CONTROLLER_ALIASES",
    "DEFAULT_CONTROLLERS",
    "ENERGY_CLOSE_FRACTION",
    "FAILED_ROTOR",
    "FAILURE_TIME",
    "FIGURE_CAPTIONS",
    "FIGURE_FILES",
    "METRICS_CSV_COLUMNS",
    "PAPER_DURATION",
    "PAPER_ROW",
    "SENSITIVITY_SEED_COUNT",
    "Claim",
    "Outcome",
    "SensitivityRow",
    "StudyResult",
    "actuator_text",
    "evaluate_claims",
    "interpretation_items",
    "metrics_csv_text",
    "random_torque_reading",
    "rc_parameters",
    "resolve_controllers",
    "run_sensitivity",
    "run_study",
    "sensitivity_blocks",
    "sensitivity_findings",
    "study_scenario",
    "table3_blocks",
    "with_disturbance_reading",
]
