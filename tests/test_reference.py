"""References: Table 2 continuity, analytic derivatives, the interface's other trajectories."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotorsmc import ConfigError
from rotorsmc.compiled.layout import R_AX, R_AY, R_AZ, R_VX, R_VY, R_VZ, R_X, R_Y, R_Z
from rotorsmc.reference import Circle, Helix, Hover, Lissajous, PaperTrajectory, Step

EDGES = PaperTrajectory().segment_edges


@pytest.mark.parametrize("edge", EDGES)
@pytest.mark.parametrize("col", [R_X, R_VX, R_Y, R_VY])
def test_table2_xy_continuous_at_every_edge(edge, col):
    ref = PaperTrajectory()
    d = 1e-9
    left, right = ref.evaluate(edge - d)[col], ref.evaluate(edge + d)[col]
    assert abs(right - left) < 1e-7, (edge, col, left, right)


def test_table2_z_steps_as_printed_and_smoothed_variant():
    ref = PaperTrajectory()
    e1, e5 = EDGES[0], EDGES[4]
    assert ref.evaluate(e1 + 1e-9)[R_Z] - ref.evaluate(e1 - 1e-9)[R_Z] == pytest.approx(
        -0.2, abs=1e-3
    )
    assert ref.evaluate(e5 + 1e-9)[R_Z] - ref.evaluate(e5 - 1e-9)[R_Z] == pytest.approx(
        0.2, abs=1e-9
    )
    smooth = PaperTrajectory(z_transition=2.0)
    for e in (e1, e5):
        assert abs(smooth.evaluate(e + 1e-9)[R_Z] - smooth.evaluate(e - 1e-9)[R_Z]) < 1e-7
        assert abs(smooth.evaluate(e + 1e-9)[R_VZ] - smooth.evaluate(e - 1e-9)[R_VZ]) < 1e-6


def test_table2_known_values():
    ref = PaperTrajectory()
    out = ref.evaluate(0.0)
    assert out[R_X] == 4.0 and out[R_Y] == 2.0  # starts where x̄0 puts the vehicle
    assert out[R_Z] == pytest.approx(4.0 / (1 + np.exp(4.5)))
    assert ref.evaluate(40.0)[R_Y] == -2.0  # row 3's -a1 read as -c1
    assert ref.evaluate(99.0)[R_Z] == pytest.approx(2 - 2 * np.cos(99 / 5))


def _check_derivatives(ref, t, h=1e-5, rtol=1e-5, atol=1e-6):
    p, m = ref.evaluate(t + h), ref.evaluate(t - h)
    mid = ref.evaluate(t)
    for pos, vel, acc in ((R_X, R_VX, R_AX), (R_Y, R_VY, R_AY), (R_Z, R_VZ, R_AZ)):
        assert (p[pos] - m[pos]) / (2 * h) == pytest.approx(mid[vel], rel=rtol, abs=atol)
        assert (p[vel] - m[vel]) / (2 * h) == pytest.approx(mid[acc], rel=rtol, abs=atol)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 100.0))
def test_table2_analytic_derivatives_match_finite_differences(t):
    ref = PaperTrajectory(z_transition=1.5)
    if np.min(np.abs(t - EDGES)) < 1e-3 or t < 1e-3:
        return  # the accelerations jump at the edges; velocities are checked continuous above
    _check_derivatives(ref, t)


@pytest.mark.parametrize(
    "ref",
    [Hover(), Step(), Circle(radius=2.0, angular_rate=0.4), Helix(), Lissajous()],
    ids=lambda r: type(r).__name__,
)
def test_other_references_derivatives(ref):
    for t in (0.3, 2.7, 11.1):
        _check_derivatives(ref, t)


def test_reference_validation():
    with pytest.raises(ConfigError, match="reference.radius"):
        Circle(radius=-1.0)
    with pytest.raises(ConfigError, match="reference.omega"):
        PaperTrajectory(omega=0.0)
    with pytest.raises(ConfigError, match="reference.position"):
        Hover(position=(1.0, 2.0))
