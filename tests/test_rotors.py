"""Tests of rotor geometry, effectiveness matrices, allocation, motor lag and rotor failure."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from rotorsmc.compiled import layout
from rotorsmc.compiled import rotors as compiled_rotors
from rotorsmc.errors import ConfigError
from rotorsmc.rotors import geometry
from rotorsmc.rotors.allocation import Allocator, Priority
from rotorsmc.rotors.geometry import (
    RotorFailure,
    RotorGeometry,
    effectiveness_matrix,
    failed_effectiveness_matrix,
    from_arms,
    hexa_plus,
    hexa_x,
    wrench_matrix,
)

SQ3_2 = math.sqrt(3.0) / 2.0
EXACT = {"rtol": 0.0, "atol": 1e-15}  # exact up to the rounding of cos/sin of 30° multiples

# ------------------------------------------------------------------------------------------
# Effectiveness matrices, written out by hand (as in PX4's ActuatorEffectivenessRotorsTest)
# ------------------------------------------------------------------------------------------


def test_hexa_x_effectiveness_matrix_exact():
    # GIVEN a hexa-X with l = 0.5 m, k_m = 0.05 m: rotors at 30°, 90°, ..., 330°, rotor 1 CW
    geometry = hexa_x(0.5, drag_to_thrust=0.05)
    # WHEN its effectiveness matrix is computed
    B = effectiveness_matrix(geometry)
    # THEN columns are (1, l sin α, -l cos α, -spin k_m)
    l, k = 0.5, 0.05
    expected = np.array(
        [
            [1.0, 1.0, 1.0, 1.0, 1.0, 1.0],  # u_z
            [l / 2, l, l / 2, -l / 2, -l, -l / 2],  # τφ = y f
            [-l * SQ3_2, 0.0, l * SQ3_2, l * SQ3_2, 0.0, -l * SQ3_2],  # τθ = -x f
            [k, -k, k, -k, k, -k],  # τψ: CW rotors (odd numbers) push the airframe CCW
        ]
    )
    np.testing.assert_allclose(B, expected, **EXACT)


def test_hexa_plus_effectiveness_matrix_exact():
    # GIVEN a hexa-+ with l = 0.5 m, k_m = 0.05 m: rotors at 0°, 60°, ..., 300°
    B = effectiveness_matrix(hexa_plus(0.5, drag_to_thrust=0.05))
    l, k = 0.5, 0.05
    expected = np.array(
        [
            [1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
            [0.0, l * SQ3_2, l * SQ3_2, 0.0, -l * SQ3_2, -l * SQ3_2],
            [-l, -l / 2, l / 2, l, l / 2, -l / 2],
            [k, -k, k, -k, k, -k],
        ]
    )
    np.testing.assert_allclose(B, expected, **EXACT)


def test_default_preset_uses_documented_numbers():
    g = hexa_x()
    l, k = geometry.DEFAULT_ARM_LENGTH, geometry.DEFAULT_DRAG_TO_THRUST
    B = effectiveness_matrix(g)
    np.testing.assert_allclose(B[1], [l / 2, l, l / 2, -l / 2, -l, -l / 2], **EXACT)
    np.testing.assert_allclose(B[3], [k, -k, k, -k, k, -k], **EXACT)
    assert g.max_thrust == (geometry.DEFAULT_MAX_THRUST,) * 6
    assert g.min_thrust == 0.0
    assert g.motor_time_constant == geometry.DEFAULT_MOTOR_TIME_CONSTANT
    assert g.max_thrust_rate == math.inf


def test_preset_sizing_reproduces_paper_inertia_and_margin():
    # The documented mass budget (module docstring) must give the paper's Izz at l = 0.68 m.
    mass, izz = 3.091, 0.7822  # Table 1
    l = geometry.DEFAULT_ARM_LENGTH
    pods, arms = 6 * 0.26, 6 * 0.05
    hub = mass - pods - arms
    izz_budget = pods * l**2 + arms * l**2 / 3 + 0.5 * hub * 0.12**2
    assert izz_budget == pytest.approx(izz, rel=0.01)
    assert l > math.sqrt(izz / mass)  # rotors lie outside the radius of gyration
    thrust_to_weight = 6 * geometry.DEFAULT_MAX_THRUST / (mass * 9.81)
    assert thrust_to_weight == pytest.approx(2.0, abs=0.05)


def test_yaw_sign_convention():
    g = hexa_x()
    B = effectiveness_matrix(g)
    spins = np.array(g.spins)
    # a CCW rotor (+1) pushes the airframe clockwise: negative τψ, -k_m per newton
    np.testing.assert_array_equal(B[3], -spins * g.drag_to_thrust)
    # speeding up the clockwise rotors alone yaws counter-clockwise without roll or pitch
    wrench = B @ (spins == -1).astype(float)
    np.testing.assert_allclose(wrench, [3.0, 0.0, 0.0, 3 * g.drag_to_thrust], atol=1e-15)


def test_lever_arm_signs():
    B = effectiveness_matrix(hexa_plus())
    # rotor 1 on the nose (x > 0): thrust pitches the nose up, i.e. negative τθ about y_B
    assert B[2, 0] < 0 and B[1, 0] == pytest.approx(0.0, abs=1e-15)
    # rotor 2 at 60° (left side, y > 0): thrust rolls right-wing-down, positive τφ about x_B
    assert B[1, 1] > 0


def test_tilted_rotor_column_by_hand():
    # rotor 2 of a hexa-X sits on the y axis (α = 90°); tilt all axes by 30° about their arm
    l, k = 0.5, 0.05
    g = from_arms(
        geometry.HEXA_X_ANGLES_DEG, l, geometry.HEXA_SPINS, tilt_deg=30.0, drag_to_thrust=k
    )
    col = wrench_matrix(g)[:, 1]
    s = 1.0  # rotor 2 turns CCW
    # axis a = (1/2, 0, √3/2) (leans clockwise seen from above); r = (0, l, 0)
    # r × a = (l √3/2, 0, -l/2); drag torque -s k a
    expected = [0.5, 0.0, SQ3_2, l * SQ3_2 - s * k / 2, 0.0, -l / 2 - s * k * SQ3_2]
    np.testing.assert_allclose(col, expected, **EXACT)
    np.testing.assert_allclose(effectiveness_matrix(g), wrench_matrix(g)[2:], **EXACT)


def test_failed_effectiveness_matrix_scales_one_column():
    g = hexa_x()
    B = effectiveness_matrix(g)
    Bf = failed_effectiveness_matrix(g, 2, 0.25)
    np.testing.assert_array_equal(Bf[:, 2], 0.25 * B[:, 2])
    np.testing.assert_array_equal(np.delete(Bf, 2, axis=1), np.delete(B, 2, axis=1))


# ------------------------------------------------------------------------------------------
# Allocation
# ------------------------------------------------------------------------------------------

OCTO_X = from_arms(np.arange(8) * 45.0 + 22.5, 0.6, [-1, 1] * 4)
QUAD_X = from_arms([45.0, 135.0, 225.0, 315.0], 0.3, [-1, 1, -1, 1], max_thrust=8.0)
IDLING = hexa_x(min_thrust=0.5, max_thrust=[10.0, 10.0, 9.0, 10.0, 11.0, 10.0])
ALLOCATORS = [
    Allocator(hexa_x()),
    Allocator(hexa_plus()),
    Allocator(hexa_x(), priority=Priority.ATTITUDE),
    Allocator(IDLING),
    Allocator(OCTO_X),
    Allocator(QUAD_X),
    Allocator(hexa_x(), informed_of=RotorFailure(rotor=0, time=1.0, remaining_fraction=0.0)),
    Allocator(hexa_plus(), informed_of=RotorFailure(rotor=3, time=1.0, remaining_fraction=0.5)),
]
ALLOCATOR_IDS = ["hexa-x", "hexa-+", "hexa-x-attitude", "idling", "octo", "quad", "failed", "half"]


LP_OPTIONS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}


def _limits(alloc: Allocator) -> tuple[float, np.ndarray]:
    return alloc.geometry.min_thrust, alloc.geometry.max_thrust_array


def _lp_line(alloc: Allocator, wa, wb, lo: float, hi: float, sense: float):
    """Extreme ``s`` (sense -1: max, +1: min) in [lo, hi] with ``wa + s wb`` reachable, or None."""
    B = alloc.effectiveness
    n = B.shape[1]
    f_min, f_max = _limits(alloc)
    c = np.zeros(n + 1)
    c[-1] = sense
    res = linprog(
        c,
        A_eq=np.hstack((B, -np.asarray(wb, dtype=float)[:, None])),
        b_eq=np.asarray(wa, dtype=float),
        bounds=[(f_min, f) for f in f_max] + [(lo, hi)],
        method="highs",
        options=LP_OPTIONS,
    )
    return res.x[-1] if res.status == 0 else None


def _lp_distance(alloc: Allocator, w) -> float:
    """L1 distance from ``w`` to the reachable set (0 if reachable)."""
    B = alloc.effectiveness
    n = B.shape[1]
    f_min, f_max = _limits(alloc)
    c = np.concatenate((np.zeros(n), np.ones(8)))
    a_eq = np.hstack((B, np.eye(4), -np.eye(4)))
    bounds = [(f_min, f) for f in f_max] + [(0, None)] * 8
    res = linprog(c, A_eq=a_eq, b_eq=w, bounds=bounds, method="highs", options=LP_OPTIONS)
    assert res.status == 0
    return res.fun


def _assert_within_limits(alloc: Allocator, f: np.ndarray) -> None:
    f_min, f_max = _limits(alloc)
    assert np.all(f >= f_min) and np.all(f <= f_max)


def _assert_min_norm(alloc: Allocator, f: np.ndarray) -> None:
    """KKT conditions of min |f|² s.t. B f = w and the limits, when the free set fixes λ."""
    B = alloc.effectiveness
    f_min, f_max = _limits(alloc)
    free = (f > f_min + 1e-9) & (f < f_max - 1e-9)
    if free.sum() < 4 or np.linalg.matrix_rank(B[:, free]) < 4:
        return
    lam = np.linalg.lstsq(B[:, free].T, f[free], rcond=None)[0]
    bt_lam = B.T @ lam
    np.testing.assert_allclose(bt_lam[free], f[free], atol=1e-8)
    assert np.all((f - bt_lam)[f <= f_min + 1e-9] >= -1e-7)  # lower-bound multipliers
    assert np.all((bt_lam - f)[f >= f_max - 1e-9] >= -1e-7)  # upper-bound multipliers


@st.composite
def reachable_case(draw):
    idx = draw(st.integers(0, len(ALLOCATORS) - 1))
    alloc = ALLOCATORS[idx]
    f_min, f_max = _limits(alloc)
    thrusts = np.array(
        [draw(st.floats(f_min, float(f_max[i]))) for i in range(alloc.geometry.n_rotors)]
    )
    return alloc, thrusts


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(reachable_case())
def test_reachable_wrench_is_reproduced_within_limits(case):
    # GIVEN a wrench that some thrusts within the limits produce
    alloc, thrusts = case
    wrench = alloc.effectiveness @ thrusts
    # WHEN it is allocated
    f, saturated = alloc.allocate(wrench)
    # THEN the allocation reproduces it, within the limits, unsaturated, with minimum norm
    _assert_within_limits(alloc, f)
    np.testing.assert_allclose(alloc.effectiveness @ f, wrench, rtol=0.0, atol=1e-9)
    assert not saturated
    _assert_min_norm(alloc, f)


def test_hover_allocation_is_the_pseudo_inverse():
    alloc = ALLOCATORS[0]
    hover = np.array([3.091 * 9.81, 0.0, 0.0, 0.0])
    f, saturated = alloc.allocate(hover)
    np.testing.assert_allclose(f, np.full(6, hover[0] / 6), rtol=1e-15)
    assert not saturated


wrench_strategy = st.tuples(
    st.floats(-20.0, 120.0),
    st.floats(-30.0, 30.0),
    st.floats(-30.0, 30.0),
    st.floats(-3.0, 3.0),
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, len(ALLOCATORS) - 1), wrench_strategy)
@example(0, (0.0, 0.0, 0.0, -1.1359647557788195e-11))  # on the boundary to the LP's tolerance
def test_any_wrench_stays_within_limits_and_flags_saturation(idx, wrench):
    alloc = ALLOCATORS[idx]
    w = np.array(wrench)
    f, saturated = alloc.allocate(w)
    _assert_within_limits(alloc, f)
    residual = np.max(np.abs(alloc.effectiveness @ f - w))
    # the flag is set iff the output wrench differs from the command
    if saturated:
        assert residual > 1e-12
    else:
        assert residual <= 1e-9
    # and it agrees with an independent LP of reachability (away from the boundary: the LP
    # meets B f = w only to its feasibility tolerance, 1e-10, so a wrench within ~1e-10 of
    # the boundary, e.g. a 1e-11 N m yaw torque at zero thrust, is reachable to the LP and
    # exactly saturated to the allocator)
    distance = _lp_distance(alloc, w)
    if distance < 1e-12:
        assert not saturated or residual <= 1e-9
    elif distance > 1e-7:
        assert saturated


@settings(max_examples=150, deadline=None)
@given(
    st.integers(0, 4),
    st.floats(10.0, 55.0),
    st.floats(-6.0, 6.0),
    st.floats(-6.0, 6.0),
    st.sampled_from([-5.0, 5.0]),
)
def test_yaw_is_given_up_first(idx, uz, tau_phi, tau_theta, tau_psi):
    # GIVEN u_z, τφ, τθ that are reachable with zero yaw, and a yaw torque that is not
    alloc = ALLOCATORS[idx]
    wa = np.array([uz, tau_phi, tau_theta, 0.0])
    wb = np.array([0.0, 0.0, 0.0, tau_psi])
    s_best = _lp_line(alloc, wa, wb, 0.0, 1.0, -1.0)
    assume(s_best is not None and s_best < 1.0 - 1e-6 and _lp_distance(alloc, wa) < 1e-12)
    # WHEN it is allocated
    f, saturated = alloc.allocate(wa + wb)
    out = alloc.effectiveness @ f
    # THEN u_z, τφ, τθ are kept exactly and yaw is the largest reachable fraction of its command
    assert saturated
    _assert_within_limits(alloc, f)
    np.testing.assert_allclose(out[:3], wa[:3], rtol=0.0, atol=1e-9)
    assert out[3] / tau_psi == pytest.approx(s_best, abs=1e-7)


@pytest.mark.parametrize("priority", list(Priority))
def test_thrust_only_saturation_clips_thrust(priority):
    alloc = Allocator(hexa_x(), priority=priority)
    f, saturated = alloc.allocate([100.0, 0.0, 0.0, 0.0])
    assert saturated
    np.testing.assert_allclose(f, np.full(6, 10.0))
    f, saturated = alloc.allocate([-5.0, 0.0, 0.0, 0.0])
    assert saturated
    np.testing.assert_allclose(f, np.zeros(6))


def test_thrust_priority_scales_roll_pitch_keeping_thrust():
    # GIVEN a roll/pitch torque too large even with zero yaw at the commanded u_z
    alloc = Allocator(hexa_x(), priority=Priority.THRUST)
    w = np.array([30.0, 40.0, -20.0, 1.0])
    f, saturated = alloc.allocate(w)
    out = alloc.effectiveness @ f
    # THEN u_z is kept, yaw is zero, and roll/pitch are scaled along their direction, maximally
    r_best = _lp_line(alloc, [30.0, 0.0, 0.0, 0.0], [0.0, 40.0, -20.0, 0.0], 0.0, 1.0, -1.0)
    assert saturated
    np.testing.assert_allclose(out[[0, 3]], [30.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(out[1:3], r_best * w[1:3], atol=1e-7)
    assert r_best < 1.0


def test_attitude_priority_trades_thrust_before_roll_pitch():
    # GIVEN a near-maximum thrust with a roll torque (PX4-style attitude priority)
    alloc = Allocator(hexa_x(), priority=Priority.ATTITUDE)
    w = np.array([59.0, 8.0, -2.0, 0.3])
    f, saturated = alloc.allocate(w)
    out = alloc.effectiveness @ f
    # THEN roll and pitch are kept, yaw is zero and u_z is the largest reachable one
    uz_best = _lp_line(alloc, [0.0, 8.0, -2.0, 0.0], [1.0, 0.0, 0.0, 0.0], -1e3, 1e3, -1.0)
    assert saturated
    np.testing.assert_allclose(out[1:], [8.0, -2.0, 0.0], atol=1e-9)
    assert out[0] == pytest.approx(min(59.0, uz_best), abs=1e-7)
    # while the THRUST priority keeps u_z and scales roll/pitch instead
    out_thrust = ALLOCATORS[0].effectiveness @ ALLOCATORS[0].allocate(w)[0]
    assert out_thrust[0] == pytest.approx(59.0, abs=1e-9)
    assert abs(out_thrust[1]) < 8.0


def test_kernel_matches_wrapper_and_wrench_kernel():
    alloc = ALLOCATORS[0]
    w = np.array([35.0, 1.0, -2.0, 0.1])
    out = np.empty(6)
    work = np.empty(layout.ALLOCATION_WORK_SIZE)
    flag = compiled_rotors.allocate(w, *alloc.kernel_args, out, work)
    f, saturated = alloc.allocate(w)
    np.testing.assert_array_equal(out, f)
    assert flag == int(saturated)
    wrench = np.empty(4)
    compiled_rotors.wrench_from_thrusts(alloc.effectiveness, f, wrench)
    # Two summation orders of the same 6-term sums (the compiled loop may contract to FMA,
    # numpy's matmul may use SIMD): they differ by rounding, a few ulps of the largest term.
    scale = np.abs(alloc.effectiveness * f).max()
    np.testing.assert_allclose(wrench, alloc.effectiveness @ f, rtol=0, atol=16 * 2.2e-16 * scale)


# ------------------------------------------------------------------------------------------
# Rotor failure
# ------------------------------------------------------------------------------------------


def test_rotor_health():
    assert compiled_rotors.rotor_health(0.9, 2, 1.0, 0.3, 2) == 1.0  # before the failure
    assert compiled_rotors.rotor_health(1.0, 2, 1.0, 0.3, 2) == 0.3  # from the failure time on
    assert compiled_rotors.rotor_health(5.0, 2, 1.0, 0.3, 1) == 1.0  # other rotors
    assert compiled_rotors.rotor_health(5.0, -1, 1.0, 0.3, 2) == 1.0  # no failure


@pytest.mark.parametrize("fraction", [0.0, 0.5])
def test_informed_allocator_compensates_a_failure_uninformed_does_not(fraction):
    g = hexa_x()
    failure = RotorFailure(rotor=1, time=2.0, remaining_fraction=fraction, allocator_informed=True)
    health = np.array([compiled_rotors.rotor_health(3.0, 1, 2.0, fraction, i) for i in range(6)])
    B_true = effectiveness_matrix(g)
    w = np.array([3.091 * 9.81, 0.5, -0.3, 0.05])
    informed, sat_informed = Allocator(g, informed_of=failure).allocate(w)
    naive, sat_naive = Allocator(g).allocate(w)
    assert not sat_informed and not sat_naive
    np.testing.assert_allclose(B_true @ (health * informed), w, atol=1e-9)
    assert np.max(np.abs(B_true @ (health * naive) - w)) > 0.1


# ------------------------------------------------------------------------------------------
# Motors
# ------------------------------------------------------------------------------------------


def _rk4(f0: float, f_cmd: float, tau: float, max_rate: float, t_end: float, steps: int):
    h = t_end / steps
    f = f0
    max_slope = 0.0
    for _ in range(steps):
        k1 = compiled_rotors.motor_derivative(f_cmd, f, tau, max_rate)
        k2 = compiled_rotors.motor_derivative(f_cmd, f + 0.5 * h * k1, tau, max_rate)
        k3 = compiled_rotors.motor_derivative(f_cmd, f + 0.5 * h * k2, tau, max_rate)
        k4 = compiled_rotors.motor_derivative(f_cmd, f + h * k3, tau, max_rate)
        max_slope = max(max_slope, abs(k1), abs(k2), abs(k3), abs(k4))
        f += h * (k1 + 2 * k2 + 2 * k3 + k4) / 6
    return f, max_slope


@pytest.mark.parametrize("tau", [0.02, geometry.DEFAULT_MOTOR_TIME_CONSTANT, 0.1])
def test_motor_step_response_has_the_time_constant(tau):
    f, _ = _rk4(0.0, 1.0, tau, math.inf, tau, 200)
    assert f == pytest.approx(1.0 - math.exp(-1.0), abs=1e-10)


def test_motor_rate_limit():
    tau, rate = 0.04, 50.0
    # a 0 -> 10 N step ramps at 50 N/s until the lag is slower: (10 - f)/τ = 50 at f = 8 N
    f, slope = _rk4(0.0, 10.0, tau, rate, 0.1, 1000)
    assert f == pytest.approx(5.0, abs=1e-12)
    assert slope <= rate
    t_switch = 8.0 / rate
    f, slope = _rk4(0.0, 10.0, tau, rate, t_switch + tau, 4000)
    assert f == pytest.approx(10.0 - 2.0 * math.exp(-1.0), abs=1e-5)
    assert slope <= rate


def test_motor_derivatives_vector():
    f_cmd = np.array([1.0, 2.0, 0.0])
    f = np.array([0.0, 2.5, 1.0])
    out = np.empty(3)
    compiled_rotors.motor_derivatives(f_cmd, f, 0.5, 1.5, out)
    np.testing.assert_allclose(out, [1.5, -1.0, -1.5])


# ------------------------------------------------------------------------------------------
# Validation and immutability
# ------------------------------------------------------------------------------------------

FLAT = [(0.0, 0.0, 1.0)] * 6
RING = [(math.cos(a), math.sin(a), 0.0) for a in np.deg2rad(geometry.HEXA_X_ANGLES_DEG)]
SPINS = geometry.HEXA_SPINS


BASE = {"positions": RING, "axes": FLAT, "spins": SPINS}


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"positions": RING[:3], "axes": FLAT[:3], "spins": SPINS[:3]}, "positions"),
        ({"positions": RING + RING[:3], "axes": FLAT + FLAT[:3], "spins": SPINS * 2}, "positions"),
        ({**BASE, "positions": [(x, 0.0, 0.0) for x in range(6)]}, "positions"),
        ({**BASE, "axes": [(0.0, 0.0, 2.0)] * 6}, "axes"),
        ({**BASE, "axes": FLAT[:5]}, "axes"),
        ({**BASE, "spins": (1, 0, 1, -1, 1, -1)}, "spins"),
        ({**BASE, "spins": (1,) * 6}, "spins"),
        ({**BASE, "drag_to_thrust": 0.0}, "drag_to_thrust"),
        ({**BASE, "max_thrust": -1.0}, "max_thrust"),
        ({**BASE, "max_thrust": [10.0] * 5}, "max_thrust"),
        ({**BASE, "min_thrust": 10.0}, "max_thrust"),
        ({**BASE, "min_thrust": -1.0}, "min_thrust"),
        ({**BASE, "motor_time_constant": -0.1}, "motor_time_constant"),
        ({**BASE, "max_thrust_rate": 0.0}, "max_thrust_rate"),
        ({**BASE, "motor_time_constant": 0.0, "max_thrust_rate": 100.0}, "max_thrust_rate"),
    ],
)
def test_geometry_validation_names_the_field(kwargs, field):
    with pytest.raises(ConfigError) as info:
        RotorGeometry(**kwargs)
    assert info.value.field == field


def test_other_validation_names_the_field():
    cases = [
        (lambda: from_arms([0, 90, 180, 270], -1.0, [1, -1, 1, -1]), "arm_length"),
        (lambda: RotorFailure(rotor=-1, time=1.0), "rotor"),
        (lambda: RotorFailure(rotor=0, time=-1.0), "time"),
        (lambda: RotorFailure(rotor=0, time=1.0, remaining_fraction=1.0), "remaining_fraction"),
        (
            lambda: Allocator(QUAD_X, informed_of=RotorFailure(rotor=5, time=0.0)),
            "informed_of.rotor",
        ),
        (lambda: Allocator(hexa_x(), priority=7), "priority"),
        (lambda: failed_effectiveness_matrix(hexa_x(), 6, 0.5), "rotor"),
        (lambda: ALLOCATORS[0].allocate([1.0, 2.0, 3.0]), "wrench"),
    ]
    for make, field in cases:
        with pytest.raises(ConfigError) as info:
            make()
        assert info.value.field == field


def test_geometry_is_immutable_and_hashable():
    g = hexa_x()
    assert g == hexa_x() and hash(g) == hash(hexa_x())
    assert g != hexa_plus()
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.drag_to_thrust = 0.1  # type: ignore[misc]
    assert not g.position_array.flags.writeable
    assert not ALLOCATORS[0].effectiveness.flags.writeable
    assert hexa_x().has_motor_dynamics and not hexa_x(motor_time_constant=0.0).has_motor_dynamics
