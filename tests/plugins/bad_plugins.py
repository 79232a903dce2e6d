"""Plug-ins that are wrong in one way each (tests/test_plugins.py)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from rotorsmc import FullStateController, SubsystemController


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
