"""The reference rotor stage (rotorsmc.reference_model.rotors) against the compiled one.

The compiled stage is called exactly as :func:`rotorsmc.compiled.closed_loop.closed_loop_rhs`
calls it, with the arrays of ``RotorConfig.to_arrays``; the reference with the configuration
objects.

Tolerances (N for thrusts; derived, not tuned)
-----------------------------------------------
Both allocators compute the least-norm thrusts of the same wrench, by different algorithms
(vertex enumeration and an active set on the compiled side; the attainable set's facets, a
bounded least-squares start and an active set on the reference side), so away from the
boundary of the attainable set they agree to rounding plus the 1e-12 N rounding slack both put
on the limits at the edge, times the sensitivity of the thrusts (< 10): measured <= 1e-11 N
over 7e4 draws. Both also put a 1e-10 N slack (``THRUST_SLACK``) on the limits to decide
attainability, but not on exactly the same thrusts; where the answer is decided by that slack
(attitude priority at the apex of the zero-torque thrust, where the roll/pitch fraction is 0
up to the slack) the thrusts differ by up to a few ``THRUST_SLACK`` times that sensitivity:
measured 7e-10 N. Hence ``THRUST_ATOL = 20 * THRUST_SLACK``. Rates are thrust differences over
τ_m; the wrench sums at most n thrusts with |B_ij| <= 1; the motor states are shared inputs, so
the actual thrusts with motor lag are bit-equal and their wrench equal to rounding.

Compiled defects this comparison found (both fixed in rotors.py, pinned below)
-------------------------------------------------------------------------------
1. The least-norm polish (``rotors._min_norm_polish``) started from a vertex with its bounds
   active; at a degenerate vertex the free columns had rank < 4, its 4 x 4 solve failed and
   it returned the vertex: thrusts that produce the wrench within the limits but are not the
   least-norm ones (up to 10 N off; 10-25 % of random draws; about one near-hover command in
   ten once a rotor of the hexa-X is lost). It now starts with every rotor free
   (``test_compiled_allocator_returns_the_least_norm_thrusts``).
2. A direction component whose products in the vertex test are subnormal (|x| < ~1e-306)
   made the interval bounds overflow (inf - inf = NaN) and an infeasible vertex pass; such
   components now count as zero (``test_compiled_allocator_handles_subnormal_torques``).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

import rotorsmc
from rotorsmc.compiled.layout import (
    ALLOCATION_WORK_SIZE,
    R_F_MIN,
    R_NB0,
    R_PRIORITY,
    W_ROTOR_SCRATCH,
)
from rotorsmc.compiled.rotors import allocate as compiled_allocate
from rotorsmc.compiled.rotors import rotor_stage as compiled_rotor_stage
from rotorsmc.conventions import N_STATE, ROTOR_OFFSET, Sig
from rotorsmc.reference_model import rotors as ref
from rotorsmc.rotors.config import RotorConfig, realistic_rotors, rotor_config_from_dict
from rotorsmc.rotors.geometry import RotorFailure, effectiveness_matrix

SCENARIO_PATH = "scenarios/rotor_failure.toml"
SCENARIO = rotorsmc.load_scenario(SCENARIO_PATH)
VEHICLE = SCENARIO.vehicle
with open(SCENARIO_PATH, "rb") as fh:
    TABLE = tomllib.load(fh)["rotors"]

THRUST_ATOL = 20 * ref.THRUST_SLACK  # N, see the module docstring
ROUNDING = 1e-13  # N (N m): sums of <= 8 products of |B| <= 1 and thrusts <= 12 N, 4 ulp
LEAST_NORM_TOL = 1e-9  # N; first-order optimality gap accepted for the reference's thrusts
LP_TOLERANCES = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}
# HiGHS drops matrix entries below 1e-9 by default (a tiny yaw share of a line's direction)
LP_OPTIONS = {**LP_TOLERANCES, "small_matrix_value": 1e-12}


def from_table(failure: dict | None = None, **changes) -> RotorConfig:
    """The scenario's [rotors] table with ``changes`` (``failure``: changes to its failure)."""
    table = {**TABLE, **changes}
    if failure is not None:
        table["failure"] = {**TABLE["failure"], **failure}
    return rotor_config_from_dict(table)


OCTO = {
    "layout": "custom",
    "angles_deg": [22.5 + 45.0 * i for i in range(8)],
    "spins": [-1, 1] * 4,
    "arm_length": 0.6,
}
QUAD = {
    "layout": "custom",
    "angles_deg": [45.0, 135.0, 225.0, 315.0],
    "spins": [-1, 1, -1, 1],
    "arm_length": 0.3,
    "max_thrust": 12.0,
}
CONFIGS = {
    "scenario": SCENARIO.rotors,  # hexa-X, thrust priority, rotor 1 lost at 50 s, told
    "attitude": from_table(priority="attitude"),
    "untold": from_table(failure={"allocator_informed": False}),
    "half-plus": from_table(layout="hexa_plus", failure={"rotor": 4, "remaining_fraction": 0.3}),
    "motor-off": from_table(motor_time_constant=0.0, priority="attitude"),
    "rate-limited": from_table(max_thrust_rate=100.0),
    "ideal": from_table(ideal=True),
    "idling": from_table(min_thrust=0.5, priority="attitude", failure={"time": 0.5}),
    "realistic": realistic_rotors(),
    "realistic-failure": realistic_rotors(RotorFailure(2, 1.0, 0.5, allocator_informed=True)),
    "octo": from_table(**OCTO, failure={"rotor": 3, "time": 1.0}),
    "quad-lost": from_table(**QUAD, motor_time_constant=0.0, failure={"time": 1.0}),
}
ARRAYS = {name: cfg.to_arrays(VEHICLE) for name, cfg in CONFIGS.items()}


# ------------------------------------------------------------------------------------------
# The compiled side, called the way kernel.closed_loop_rhs calls it
# ------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class CompiledStage:
    applied: np.ndarray
    thrust_rates: np.ndarray
    thrusts: np.ndarray
    saturated: bool
    commands: np.ndarray  # the allocator's thrust commands (the stage's scratch)


def run_compiled_stage(name: str, t: float, commanded, thrust_states) -> CompiledStage:
    n = CONFIGS[name].geometry.n_rotors
    x = np.zeros(N_STATE)
    x[ROTOR_OFFSET : ROTOR_OFFSET + n] = thrust_states
    ws = np.zeros(4 + W_ROTOR_SCRATCH)  # the commanded wrench at ws[0:4], scratch after it
    ws[:4] = commanded
    dx = np.zeros((1, N_STATE))
    sig = np.zeros(int(Sig.N))
    sat = compiled_rotor_stage(float(t), x, *ARRAYS[name].as_tuple(), ws, 0, 4, dx, 0, sig)
    return CompiledStage(
        applied=ws[:4].copy(),
        thrust_rates=dx[0, ROTOR_OFFSET : ROTOR_OFFSET + n].copy(),
        thrusts=sig[Sig.F0 : Sig.F0 + n].copy(),
        saturated=bool(sat),
        commands=ws[4 : 4 + n].copy(),
    )


def run_compiled_allocator(name: str, informed: bool, wrench) -> tuple[np.ndarray, bool]:
    """rotors.allocate on allocator k of the kernel arrays (k = 1: told of the failure)."""
    a = ARRAYS[name]
    k = int(informed)
    n = CONFIGS[name].geometry.n_rotors
    nb = int(a.rot[R_NB0 + k])  # R_NB1 follows R_NB0
    out = np.empty(n)
    sat = compiled_allocate(
        np.asarray(wrench, dtype=float),
        a.B[k, :, :n],
        a.B_pinv[k, :n, :],
        float(a.rot[R_F_MIN]),
        a.f_max[k, :n],
        a.partitions[k, :nb, :n],
        a.basis_inv[k, :nb],
        a.vertex_offsets[k, :nb],
        int(a.rot[R_PRIORITY]),
        out,
        np.empty(ALLOCATION_WORK_SIZE),
    )
    return out, bool(sat)


# ------------------------------------------------------------------------------------------
# Independent checks
# ------------------------------------------------------------------------------------------


def optimality_gap(problem: ref.AllocationProblem, f: np.ndarray) -> float:
    """How much ½|f|² falls, to first order, along the best feasible direction (|d|_∞ <= 1).

    An LP: min f·d subject to B d = 0, d_i >= 0 at the lower limit, <= 0 at the upper one.
    Zero for the least-norm thrusts (the problem is convex), negative otherwise.
    """
    lo, hi = problem.limits.lower, problem.limits.upper
    at_lower = f <= lo + 1e-9
    at_upper = f >= hi - 1e-9
    bounds = [(0.0 if at_lower[i] else -1.0, 0.0 if at_upper[i] else 1.0) for i in range(len(f))]
    b = problem.effectiveness
    res = linprog(f, A_eq=b, b_eq=np.zeros(4), bounds=bounds, method="highs", options=LP_TOLERANCES)
    assert res.status == 0
    return res.fun


def assert_allocations_agree(problem, compiled, compiled_sat, reference) -> str:
    """The reference allocation equals the compiled one (within THRUST_ATOL)."""
    assert reference.saturated == compiled_sat
    assert problem.limits.contain(reference.thrusts, 0.0)
    # what the allocation keeps of the command is the same either way
    kept_ref = problem.effectiveness @ reference.thrusts
    kept_compiled = problem.effectiveness @ compiled
    np.testing.assert_allclose(kept_ref, kept_compiled, rtol=0, atol=8 * THRUST_ATOL)
    np.testing.assert_allclose(compiled, reference.thrusts, rtol=0, atol=THRUST_ATOL)
    return "equal"


# ------------------------------------------------------------------------------------------
# Strategies
# ------------------------------------------------------------------------------------------

NAMES = sorted(CONFIGS)


def floats(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Floats in [lo, hi] (subnormal values included)."""
    return st.floats(lo, hi)


@st.composite
def commanded_wrench(draw, problem: ref.AllocationProblem):
    """Attainable (B of thrusts within the limits, often at a limit), near hover, or wild."""
    kind = draw(st.sampled_from(["attainable", "hover", "wild"]))
    if kind == "attainable":
        lo, hi = problem.limits.lower, problem.limits.upper
        f = [draw(floats(lo, float(h))) for h in hi]
        return tuple(float(v) for v in problem.effectiveness @ np.array(f))
    if kind == "hover":
        ranges = ((15.0, 45.0), (-3.0, 3.0), (-3.0, 3.0), (-0.8, 0.8))
    else:
        ranges = ((-20.0, 120.0), (-30.0, 30.0), (-30.0, 30.0), (-3.0, 3.0))
    return tuple(draw(floats(a, b)) for a, b in ranges)


@st.composite
def allocation_case(draw):
    name = draw(st.sampled_from(NAMES))
    cfg = CONFIGS[name]
    informed = cfg.failure is not None and cfg.failure.allocator_informed and draw(st.booleans())
    problem = ref.allocation_problem(cfg, informed)
    return name, informed, draw(commanded_wrench(problem))


@st.composite
def stage_case(draw):
    name = draw(st.sampled_from(NAMES))
    cfg = CONFIGS[name]
    t_fail = cfg.failure.time if cfg.failure is not None else 1.0
    t = draw(st.sampled_from([0.0, t_fail - 1e-3, t_fail, t_fail + 0.5]))
    t = max(t, 0.0)
    informed = ref.allocator_informed(cfg, t)
    wrench = draw(commanded_wrench(ref.allocation_problem(cfg, informed)))
    n = cfg.geometry.n_rotors
    states = np.array(draw(st.lists(st.floats(0.0, 12.0), min_size=n, max_size=n)))
    return name, t, wrench, states


SETTINGS = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ------------------------------------------------------------------------------------------
# Allocation
# ------------------------------------------------------------------------------------------


@SETTINGS
@given(allocation_case())
@example(("realistic", False, (0.0, 0.0, 0.0, -1.1359647557788195e-11)))  # boundary, to 1e-10
@example(("realistic", False, (0.0, 0.0, 0.0, 0.0)))
@example(("realistic", False, (60.0, 0.0, 0.0, 1e-12)))  # the apex of the attainable set
@example(("scenario", True, (30.32, 0.0, 0.0, 0.0)))  # hover on five rotors
@example(("quad-lost", True, (20.0, 1.0, -1.0, 0.1)))  # rank 3: the clipped pseudo-inverse
def test_allocation_matches_the_compiled_allocator(case):
    # GIVEN a configuration, healthy or told of its failure, and a commanded wrench
    name, informed, wrench = case
    problem = ref.allocation_problem(CONFIGS[name], informed)
    # WHEN both allocators allocate it
    compiled, compiled_sat = run_compiled_allocator(name, informed, wrench)
    reference = ref.allocate(problem, np.array(wrench))
    # THEN they agree on saturation, on the wrench kept and on the thrusts (least norm)
    assert_allocations_agree(problem, compiled, compiled_sat, reference)


def test_hover_allocation_is_the_pseudo_inverse():
    problem = ref.allocation_problem(CONFIGS["realistic"], False)
    hover = VEHICLE.mass * VEHICLE.gravity
    allocation = ref.allocate(problem, np.array([hover, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(allocation.thrusts, np.full(6, hover / 6), rtol=1e-15)
    assert not allocation.saturated


@pytest.mark.filterwarnings("ignore:Unrecognized options detected")  # small_matrix_value
@settings(max_examples=60, deadline=None)
@given(
    st.sampled_from(["realistic", "idling", "octo", "half-plus"]),
    st.booleans(),
    st.tuples(*(st.floats(-1.0, 1.0) for _ in range(8))),
    st.floats(-30.0, 30.0),
)
def test_attainable_interval_on_a_line_equals_the_lp(name, informed, numbers, scale):
    # GIVEN a line w(s) = origin + s direction through the wrench space
    cfg = CONFIGS[name]
    informed = informed and cfg.failure is not None
    problem = ref.allocation_problem(cfg, informed)
    origin = np.array(numbers[:4]) * [40.0, 10.0, 10.0, 1.0] + [30.0, 0.0, 0.0, 0.0]
    direction = np.array(numbers[4:]) * [scale, scale, scale, scale / 10]
    # WHEN the facets of the attainable set bound s, and an LP finds min s and max s with
    # B f = w(s) within the limits (each row in thrust units: divided by its largest |B_rj|,
    # so that the LP's tolerance is 1e-10 N on every row, the stiff yaw row included)
    interval = problem.attainable.line_interval(origin, direction, (-100.0, 100.0), 0.0)
    b, n = problem.effectiveness, problem.effectiveness.shape[1]
    rows = 1.0 / np.max(np.abs(b), axis=1)
    bounds = [(problem.limits.lower, float(h)) for h in problem.limits.upper] + [(-100.0, 100.0)]
    extremes = []
    for sense in (1.0, -1.0):
        res = linprog(
            np.r_[np.zeros(n), sense],
            A_eq=rows[:, None] * np.hstack((b, -direction[:, None])),
            b_eq=rows * origin,
            bounds=bounds,
            method="highs",
            options=LP_OPTIONS,
        )
        extremes.append(res.x[-1] if res.status == 0 else None)
    # THEN they agree, to 10 times the LP's feasibility tolerance over |direction| (in N)
    tol = 1e-9 / max(np.max(np.abs(rows * direction)), 1e-3)
    if interval is None or extremes[0] is None:
        width = 0.0 if interval is None else interval[1] - interval[0]
        lp_width = 0.0 if extremes[0] is None else extremes[1] - extremes[0]
        assert max(width, lp_width) <= tol  # empty to one and a point to the other at most
    else:
        np.testing.assert_allclose(interval, extremes, rtol=0, atol=tol)


@settings(max_examples=80, deadline=None)
@given(allocation_case())
def test_reference_thrusts_are_least_norm(case):
    # GIVEN any command, WHEN the reference allocates it
    name, informed, wrench = case
    problem = ref.allocation_problem(CONFIGS[name], informed)
    allocation = ref.allocate(problem, np.array(wrench))
    # THEN no feasible direction lowers the norm of the thrusts (for the wrench they produce)
    if problem.attainable is not None:
        assert optimality_gap(problem, allocation.thrusts) >= -LEAST_NORM_TOL


# The scenario's own post-failure hover (a tiny yaw torque saturates five rotors) and an
# unsaturated wrench of the healthy hexa-X that the pseudo-inverse does not solve.
DEFECT_CASES = [
    ("scenario", True, (30.0, 0.1, 0.2, 0.01)),
    ("realistic", False, (29.305054, 4.368673, -5.602544, 0.148881)),
]


@pytest.mark.parametrize("case", DEFECT_CASES)
def test_compiled_allocator_returns_the_least_norm_thrusts(case):
    name, informed, wrench = case
    problem = ref.allocation_problem(CONFIGS[name], informed)
    compiled, compiled_sat = run_compiled_allocator(name, informed, wrench)
    reference = ref.allocate(problem, np.array(wrench))
    assert assert_allocations_agree(problem, compiled, compiled_sat, reference) == "equal"


@pytest.mark.parametrize(
    "case",
    [
        ("realistic", False, (80.0, 20.0, -20.0, 5e-324)),  # keeps yaw, u_z 30 N instead of 60
        ("attitude", True, (15.0, 0.0, -1.0, 5e-324)),  # u_z 16.7 N instead of 15
        ("attitude", False, (0.0, 8.445665036069102e-308, -12.0, 0.0)),  # a rotor at 10 N
    ],
)
def test_compiled_allocator_handles_subnormal_torques(case):
    name, informed, wrench = case
    problem = ref.allocation_problem(CONFIGS[name], informed)
    compiled, compiled_sat = run_compiled_allocator(name, informed, wrench)
    reference = ref.allocate(problem, np.array(wrench))
    # the reference allocates it as the same command with the tiny torque set to 0
    rounded = ref.allocate(problem, np.array([v if abs(v) > 1e-300 else 0.0 for v in wrench]))
    np.testing.assert_array_equal(reference.thrusts, rounded.thrusts)
    assert_allocations_agree(problem, compiled, compiled_sat, reference)


# ------------------------------------------------------------------------------------------
# The whole stage
# ------------------------------------------------------------------------------------------


@SETTINGS
@given(stage_case())
@example(("ideal", 60.0, (80.0, 20.0, -20.0, 2.0), np.full(6, 3.0)))
@example(("scenario", 50.0, (30.32, 0.0, 0.0, 0.01), np.full(6, 5.05)))  # at the failure time
@example(("untold", 51.0, (30.32, 0.5, 0.0, 0.0), np.full(6, 5.05)))
def test_rotor_stage_matches_the_compiled_stage(case):
    # GIVEN a configuration, a time before/at/after its failure, a command, thrust states
    name, t, commanded, states = case
    cfg = CONFIGS[name]
    # WHEN both stages run
    compiled = run_compiled_stage(name, t, commanded, states)
    reference = ref.rotor_stage(cfg, VEHICLE, t, commanded, states.copy())
    # THEN the allocations agree ...
    informed = ref.allocator_informed(cfg, t)
    problem = ref.allocation_problem(cfg, informed)
    allocation = ref.allocate(problem, np.array(commanded))
    commands, allocation_sat = run_compiled_allocator(name, informed, commanded)
    if not cfg.ideal:
        assert compiled.saturated == allocation_sat
    assert_allocations_agree(problem, compiled.commands, allocation_sat, allocation)
    mine, cmd_atol = reference, THRUST_ATOL
    # ... and so do the rates, the thrusts, the wrench and the flag
    assert mine.saturated == compiled.saturated
    motor = cfg.geometry.has_motor_dynamics and not cfg.ideal
    if motor:
        np.testing.assert_array_equal(mine.thrusts, compiled.thrusts)  # health * state
        rate_atol = cmd_atol / cfg.geometry.motor_time_constant
        np.testing.assert_allclose(mine.thrust_rates, compiled.thrust_rates, rtol=0, atol=rate_atol)
        wrench_atol = ROUNDING
    else:
        np.testing.assert_array_equal(mine.thrust_rates, np.zeros(cfg.geometry.n_rotors))
        np.testing.assert_allclose(mine.thrusts, compiled.thrusts, rtol=0, atol=cmd_atol)
        wrench_atol = cfg.geometry.n_rotors * cmd_atol + ROUNDING  # |B_ij| <= 1
    if cfg.ideal:
        np.testing.assert_array_equal(mine.applied, commanded)
    np.testing.assert_allclose(mine.applied, compiled.applied, rtol=0, atol=wrench_atol)


def test_failure_keeps_the_remaining_fraction_from_the_failure_time():
    cfg = CONFIGS["half-plus"]  # rotor 4 (index 3) keeps 30 % from t = 50 s, motors lag
    states = np.array([5.0, 5.5, 6.0, 6.5, 7.0, 7.5])
    before = ref.rotor_stage(cfg, VEHICLE, 49.999, (30.0, 0.0, 0.0, 0.0), states)
    at = ref.rotor_stage(cfg, VEHICLE, 50.0, (30.0, 0.0, 0.0, 0.0), states)
    np.testing.assert_array_equal(before.thrusts, states)
    expected = states.copy()
    expected[3] *= 0.3
    np.testing.assert_array_equal(at.thrusts, expected)
    b = effectiveness_matrix(cfg.geometry)
    np.testing.assert_allclose(at.applied, b @ expected, rtol=0, atol=ROUNDING)


def test_motor_lag_and_rate_limit():
    cfg = CONFIGS["rate-limited"]  # τ_m = 0.04 s, |ḟ| <= 100 N/s
    hover = VEHICLE.mass * VEHICLE.gravity
    states = np.array([5.0, 5.0, 5.0, 5.0, 5.0, 0.0])
    out = ref.rotor_stage(cfg, VEHICLE, 0.0, (hover, 0.0, 0.0, 0.0), states)
    f_cmd = hover / 6  # 5.05 N
    expected = np.r_[np.full(5, (f_cmd - 5.0) / 0.04), 100.0]  # 126 N/s limited to 100
    np.testing.assert_allclose(out.thrust_rates, expected, rtol=0, atol=1e-12)
    assert math.isinf(CONFIGS["scenario"].geometry.max_thrust_rate)


def test_ideal_mode_passes_the_command_and_reports_the_allocation():
    cfg = CONFIGS["ideal"]
    commanded = (80.0, 20.0, -20.0, 2.0)  # far out of reach
    out = ref.rotor_stage(cfg, VEHICLE, 60.0, commanded, np.full(6, 3.0))
    assert out.applied == commanded and not out.saturated
    np.testing.assert_array_equal(out.thrust_rates, np.zeros(6))
    problem = ref.allocation_problem(cfg, True)
    expected = ref.allocate(problem, np.array(commanded)).thrusts * ref.rotor_health(cfg, 60.0)
    np.testing.assert_array_equal(out.thrusts, expected)
