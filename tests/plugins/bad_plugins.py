"""Plug-ins that are wrong in one way each (tests/test_plugins.py)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from rotorsmc import FullStateController, SubsystemController
from rotorsmc.plugins import StateEstimator


@njit(cache=True)
def _wrong_signature(t, error, state):
    return 0.0


@dataclass(frozen=True)
class WrongSignature(SubsystemController):
    law = _wrong_signature


def _returns_array(t, error, state, params, subsystem, state_rate, diagnostics):
    return error


@dataclass(frozen=True)
class ReturnsArray(SubsystemController):
    law = _returns_array


def _nan_output(t, error, state, params, subsystem, state_rate, diagnostics):
    return math.nan


@dataclass(frozen=True)
class NaNOutput(SubsystemController):
    law = _nan_output


def _raises(t, error, state, params, subsystem, state_rate, diagnostics):
    raise ValueError("gain table is empty")


@dataclass(frozen=True)
class Raises(SubsystemController):
    law = _raises


@dataclass(frozen=True)
class NoLaw(SubsystemController):
    pass


class NotAPlugin:
    pass


@njit(cache=True)
def _nan_later(t, error, state, params, subsystem, state_rate, diagnostics):
    if t > 0.25:
        return math.nan
    return -(2.0 * error[0] + 1.0 * error[1])


@dataclass(frozen=True)
class NaNLater(SubsystemController):
    """Flies, then gives NaN after 0.25 s: a diverged run, not an error."""

    law = _nan_later


def _python_pd(t, error, state, params, subsystem, state_rate, diagnostics):
    return -(2.0 * error[0] + 1.0 * error[1])


@dataclass(frozen=True)
class PythonOnly(SubsystemController):
    """A plain Python law: the reference backend only."""

    law = _python_pd


def _full_state_returns(t, plant_state, reference, params, state, state_rate, diagnostics, action):
    return 1.0


@dataclass(frozen=True)
class FullStateReturns(FullStateController):
    law = _full_state_returns


def _pd_law(t, error, state, params, subsystem, state_rate, diagnostics):
    return -(params[0] * error[0] + params[1] * error[1])


@dataclass(frozen=True)
class BuggyRows(SubsystemController):
    """parameter_rows with a bug: a missing key."""

    kp: float = 2.0
    kd: float = 1.0
    law = _pd_law

    def parameter_rows(self, nominal):
        return [[self.kp, nominal.input_gains["roll"]]] * 4


def _writes_a_state(t, error, state, params, subsystem, state_rate, diagnostics):
    state_rate[0] = error[0]
    return -error[0]


@dataclass(frozen=True)
class WritesStateWithoutStates(SubsystemController):
    """Writes state_rate[0] but declares no state (n_states = 0)."""

    law = _writes_a_state


class NotADataclass(SubsystemController):
    """Fields written as a dataclass's, without the decorator."""

    kp: float = 2.0
    kd: float = 1.0
    law = _pd_law


@dataclass(frozen=True)
class TableWithRoll(SubsystemController):
    """A table keyed by subsystem with a key that is none."""

    kp: dict = None
    kd: float = 1.0
    law = _pd_law

    def __post_init__(self):
        if self.kp is None:
            object.__setattr__(self, "kp", {"z": 2.0, "roll": 2.0, "theta": 2.0, "psi": 2.0})


def _estimator_wrong_args(t, measured, estimate):
    return None


@dataclass(frozen=True)
class EstimatorWrongArgs(StateEstimator):
    estimate = _estimator_wrong_args
