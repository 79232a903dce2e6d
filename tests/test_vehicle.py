"""The plant: validation, equilibrium, paper vs rigid-body model, torque-free invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotorsmc import ConfigError, Vehicle
from rotorsmc.conventions import S
from rotorsmc.integrator import BOGACKI_SHAMPINE
from rotorsmc.vehicle import accelerations


def test_table1_derived_quantities():
    v = Vehicle()
    assert v.a1 == pytest.approx(0.5059 * 0.7822 - 0.0910**2, rel=1e-15)
    b = v.input_gains
    assert b["phi"] == pytest.approx(0.7822 / v.a1)
    assert b["theta"] == pytest.approx(1 / 0.4119)
    assert b["psi"] == pytest.approx(0.5059 / v.a1)
    assert v.hover_thrust == pytest.approx(3.091 * 9.81)
    np.testing.assert_array_equal(v.inertia_matrix, v.inertia_matrix.T)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"mass": -1.0}, "vehicle.mass"),
        ({"mass": 0.0}, "vehicle.mass"),
        ({"Ixx": 0.01, "Ixz": 0.5}, "vehicle.inertia"),
        ({"Iyy": -0.4}, "vehicle.inertia"),
        ({"mass": "heavy"}, "vehicle.mass"),
        ({"Ixy": 0.01}, "vehicle.Ixy"),
        ({"model": "quaternion"}, "vehicle.model"),
    ],
)
def test_invalid_vehicle_names_the_field(kwargs, field):
    with pytest.raises(ConfigError) as info:
        Vehicle(**kwargs)
    assert info.value.field == field
    assert field in str(info.value)


def test_rigid_body_accepts_full_tensor():
    v = Vehicle(Ixy=0.01, Iyz=-0.02, model="rigid_body")
    assert np.all(np.linalg.eigvalsh(v.inertia_matrix) > 0)


@pytest.mark.parametrize("model", ["paper", "rigid_body"])
def test_hover_is_an_equilibrium(model):
    v = Vehicle(model=model)
    x = np.zeros(12)
    acc = accelerations(v, x, v.hover_thrust, (0.0, 0.0, 0.0))
    np.testing.assert_allclose(acc, 0.0, atol=1e-15)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-1, 1), min_size=6, max_size=6),
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
)
def test_paper_and_rigid_body_agree_at_small_angles(direction, torque):
    """Eq 2 is eq 1 with ω = η̇: at angles and rates of size ε the models differ by O(ε)."""
    paper, rigid = Vehicle(), Vehicle(model="rigid_body")
    d = np.asarray(direction)
    diffs = []
    for eps in (1e-2, 1e-3):
        x = np.zeros(12)
        x[[S.PHI, S.THETA, S.PSI]] = eps * d[:3]
        x[[S.P, S.Q, S.R]] = eps * d[3:]
        a_p = accelerations(paper, x, paper.hover_thrust, torque)
        a_r = accelerations(rigid, x, rigid.hover_thrust, torque)
        np.testing.assert_array_equal(a_p[:3], a_r[:3])  # same translational dynamics
        diffs.append(np.max(np.abs(a_p[3:] - a_r[3:])))
    # First order in ε: with d(ε) = a ε + r(ε), |r(ε)| <= B ε², the difference at ε1 = ε0/10
    # is at most a tenth of the one at ε0 plus B (ε1² + ε0²/10) (triangle inequality; a bare
    # ratio bound fails where a ε0 and r(ε0) nearly cancel). B = 5: the second-order
    # coefficient over |direction|, |torque| <= 1 peaks at 3.4 (the box's corners, Table 1).
    second_order = 5.0 * (1e-3**2 + 1e-2**2 / 10)
    assert diffs[1] <= 0.1 * diffs[0] + second_order + 1e-13
    assert diffs[0] <= 0.05 * (1.0 + np.max(np.abs(torque))) + 1e-12


def _rotation(phi, theta, psi):
    cf, sf, ct, sth, cp, sp = (
        math.cos(phi),
        math.sin(phi),
        math.cos(theta),
        math.sin(theta),
        math.cos(psi),
        math.sin(psi),
    )
    rz = np.array([[cp, -sp, 0], [sp, cp, 0], [0, 0, 1]])
    ry = np.array([[ct, 0, sth], [0, 1, 0], [-sth, 0, ct]])
    rx = np.array([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
    return rz @ ry @ rx


def _body_rates(x):
    phi, theta = x[S.PHI], x[S.THETA]
    return np.array(
        [
            x[S.P] - math.sin(theta) * x[S.R],
            math.cos(phi) * x[S.Q] + math.sin(phi) * math.cos(theta) * x[S.R],
            -math.sin(phi) * x[S.Q] + math.cos(phi) * math.cos(theta) * x[S.R],
        ]
    )


def _invariants(v, x):
    w = _body_rates(x)
    inertia = v.inertia_matrix
    energy = 0.5 * w @ inertia @ w
    momentum = _rotation(x[S.PHI], x[S.THETA], x[S.PSI]) @ inertia @ w
    return energy, momentum


def _torque_free_drift(h, duration=2.0):
    """Integrate the attitude of the rigid body with BS3, no torque; invariant drift."""
    v = Vehicle(Ixy=0.02, Iyz=-0.015, model="rigid_body")
    a, b, c = BOGACKI_SHAMPINE.arrays()
    x = np.zeros(12)
    x[[S.PHI, S.THETA, S.PSI]] = 0.2, -0.1, 0.3
    x[[S.P, S.Q, S.R]] = 1.0, -0.7, 0.5
    e0, l0 = _invariants(v, x)

    def f(state):
        acc = accelerations(v, state, 0.0, (0.0, 0.0, 0.0))
        dx = np.zeros(12)
        dx[[S.PHI, S.THETA, S.PSI]] = state[[S.P, S.Q, S.R]]
        dx[[S.P, S.Q, S.R]] = acc[3:]
        return dx

    for _ in range(round(duration / h)):
        k = []
        for s in range(len(b)):
            k.append(f(x + h * sum(a[s, q] * k[q] for q in range(s))))
        x = x + h * sum(b[s] * k[s] for s in range(len(b)))
    e1, l1 = _invariants(v, x)
    return abs(e1 - e0) / e0, np.linalg.norm(l1 - l0) / np.linalg.norm(l0)


def test_torque_free_rigid_body_conserves_energy_and_momentum_at_third_order():
    coarse = _torque_free_drift(0.02)
    fine = _torque_free_drift(0.01)
    print("relative drift (energy, momentum) at h=0.02:", coarse, "h=0.01:", fine)
    assert coarse[0] < 1e-4 and coarse[1] < 1e-4
    for c, f in zip(coarse, fine, strict=True):
        ratio = c / f
        assert 5.5 < ratio < 11.0, ratio  # 2^3 = 8 for a third-order method
