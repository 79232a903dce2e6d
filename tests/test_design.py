"""Tests of the attractive-ellipsoid design (Section IV, eq 6-38; Section V.B, eq 50-53).

Run with ``pytest -s tests/test_design.py`` to see the eigenvalues and designs printed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from rotorsmc.design.ellipsoid_lmi import (
    PAPER_ALPHA2,
    PAPER_EPSILON,
    PAPER_R_ANGLES,
    PAPER_R_Z,
    PAPER_X,
    PAPER_Y_ANGLES,
    PAPER_Y_Z,
    bilinear_lmi_matrix,
    check_bilinear,
    check_lmi,
    design_lmi,
    lmi_matrix,
    optimal_X_for_fixed_R,
    scalar_fixed_R_X_min,
    ultimate_bound,
)
from rotorsmc.design.regular_form import (
    Q_matrices,
    paper_transformation,
    split_system,
    transformation_matrix,
)
from rotorsmc.design.sliding_bounds import (
    disturbance_bounds_transformed,
    reach_time,
    reaching_rho,
    zeta_bound,
)
from rotorsmc.design.surface_filter import (
    PAPER_SURFACE_GAINS,
    is_hurwitz,
    surface_gains,
    surface_roots,
)
from rotorsmc.errors import ConfigError, DesignError

DOUBLE_INTEGRATOR = np.array([[0.0, 1.0], [0.0, 0.0]])

# Section V.B as printed (errata: the two 𝒜 are swapped, the ℬ are not T B).
PRINTED_A_Z = np.array([[0.0, -1.0], [0.0, 0.0]])
PRINTED_A_H = np.array([[0.0, -0.01], [0.0, 0.0]])
PRINTED_B_Z = np.array([[0.0], [1.0]])
PRINTED_B_H = np.array([[0.0], [1e4]])

# (name, 𝒜12 from T, printed Y, printed R) for the paper's two kinds of subsystem.
PAPER_POINTS = [
    ("angles", -1.0, PAPER_Y_ANGLES, PAPER_R_ANGLES),
    ("z", -0.01, PAPER_Y_Z, PAPER_R_Z),
]


def _eig2(a: float, b: float, c: float) -> np.ndarray:
    """Eigenvalues of the symmetric 2x2 [[a, b], [b, c]], by the closed form (ascending).

    The one of larger magnitude is ``mean ± radius`` (no cancellation); the other is
    ``det / that`` so that a tiny eigenvalue next to a large one keeps its digits.
    """
    mean = 0.5 * (a + c)
    radius = math.hypot(0.5 * (a - c), b)
    big = mean - radius if mean < 0 else mean + radius
    small = (a * c - b * b) / big
    return np.sort([big, small])


# ---------------------------------------------------------------------------------------------
# Transformation and blocks (eq 6, 7, 13, 14, 50)
# ---------------------------------------------------------------------------------------------


def test_paper_transformations_are_eq_50():
    np.testing.assert_array_equal(paper_transformation("z"), np.diag([-1.0, 100.0]))
    for name in ("phi", "theta", "psi"):
        np.testing.assert_array_equal(paper_transformation(name), np.diag([-1.0, 1.0]))
    with pytest.raises(ConfigError, match="subsystem"):
        paper_transformation("x")


@pytest.mark.parametrize("b", [1.0, 2.0357, 1.0 / 0.4119])
def test_eq6_transformation_of_double_integrator(b):
    T = transformation_matrix(DOUBLE_INTEGRATOR, [0.0, b])
    np.testing.assert_allclose(T, np.diag([-1.0, b]), atol=1e-15)
    ts = split_system(DOUBLE_INTEGRATOR, [0.0, b], T)
    # the paper's orientation: z1 = -e1 and 𝒜12 < 0
    np.testing.assert_allclose(ts.A_cal, [[0.0, -1.0 / b], [0.0, 0.0]], atol=1e-15)
    np.testing.assert_allclose(ts.B_cal, [[0.0], [b * b]], atol=1e-15)


def test_paper_blocks_computed_from_T_and_printed_discrepancy():
    ts_z = split_system(DOUBLE_INTEGRATOR, [0.0, 1.0], paper_transformation("z"), 1)
    np.testing.assert_allclose(ts_z.A_cal, [[0.0, -0.01], [0.0, 0.0]], atol=1e-15)
    np.testing.assert_allclose(ts_z.B_cal, [[0.0], [100.0]], atol=1e-12)
    b_phi = 0.7822 / (0.5059 * 0.7822 - 0.0910**2)
    ts_h = split_system(DOUBLE_INTEGRATOR, [0.0, b_phi], paper_transformation("phi"), 1)
    np.testing.assert_allclose(ts_h.A_cal, [[0.0, -1.0], [0.0, 0.0]], atol=1e-15)
    np.testing.assert_allclose(ts_h.B_cal, [[0.0], [b_phi]], atol=1e-12)
    # the printed 𝒜_z is the computed 𝒜_h and vice versa; the printed ℬ are not T B
    np.testing.assert_array_equal(ts_z.A_cal, PRINTED_A_H)
    np.testing.assert_array_equal(ts_h.A_cal, PRINTED_A_Z)
    assert not np.allclose(ts_z.A_cal, PRINTED_A_Z)
    assert not np.allclose(ts_z.B_cal, PRINTED_B_Z)
    assert not np.allclose(ts_h.B_cal, PRINTED_B_H)
    assert ts_z.A11.shape == (1, 1) and ts_z.A12.shape == (1, 1) and ts_z.B2.shape == (1, 1)
    assert (ts_z.n, ts_z.m) == (2, 1)


def test_q_matrices_match_printed_q2():
    ts_z = split_system(DOUBLE_INTEGRATOR, [0.0, 1.0], paper_transformation("z"))
    ts_h = split_system(DOUBLE_INTEGRATOR, [0.0, 1.0], paper_transformation("phi"))
    q_h = Q_matrices(ts_h, PAPER_R_ANGLES)
    q_z = Q_matrices(ts_z, PAPER_R_Z)
    np.testing.assert_allclose(q_h.Q1, [[0.0]])
    np.testing.assert_allclose(q_z.Q1, [[0.0]])
    np.testing.assert_allclose(q_h.Q2, [[1.674]], rtol=1e-12)
    np.testing.assert_allclose(q_z.Q2, [[1.67487]], rtol=1e-12)
    # printed Q_h2 = 1.6748, Q_z2 = 1.6749 (four decimals)
    assert abs(q_h.Q2[0, 0] - 1.6748) < 1e-3 and abs(q_z.Q2[0, 0] - 1.6749) < 1e-4


def test_split_system_rejects_a_T_that_does_not_decouple_the_input():
    with pytest.raises(ConfigError, match="T B must vanish"):
        split_system(DOUBLE_INTEGRATOR, [1.0, 1.0], np.eye(2))
    with pytest.raises(ConfigError, match="invertible"):
        split_system(DOUBLE_INTEGRATOR, [0.0, 1.0], np.zeros((2, 2)))
    with pytest.raises(ConfigError, match="full column rank"):
        transformation_matrix(np.eye(3), np.ones((3, 2)))


@settings(max_examples=40, deadline=None)
@given(st.data())
def test_transformation_matrix_general_properties(data):
    n = data.draw(st.integers(2, 6), label="n")
    m = data.draw(st.integers(1, min(3, n - 1)), label="m")
    elems = st.floats(-3, 3, allow_nan=False, allow_subnormal=False)
    A = data.draw(arrays(float, (n, n), elements=elems), label="A")
    B = data.draw(arrays(float, (n, m), elements=elems), label="B")
    assume(np.linalg.svd(B, compute_uv=False)[-1] > 1e-2)
    T = transformation_matrix(A, B)
    np.testing.assert_array_equal(T, transformation_matrix(A, B))  # deterministic
    ts = split_system(A, B, T, m)
    np.testing.assert_allclose(ts.B_cal[: n - m], 0.0, atol=1e-12)
    np.testing.assert_allclose(ts.B2, B.T @ B, atol=1e-10)
    np.testing.assert_allclose(T[: n - m] @ T[: n - m].T, np.eye(n - m), atol=1e-10)
    np.testing.assert_allclose(ts.A_cal @ T, T @ A, atol=1e-9)  # 𝒜 = T A T^-1
    for row in ts.A12:
        if np.max(np.abs(row)) > 1e-9:
            # the documented sign rule: the largest entry (first among near-ties) is negative
            k = np.flatnonzero(np.abs(row) >= np.abs(row).max() * (1 - 1e-9))[0]
            assert row[k] < 0.0


# ---------------------------------------------------------------------------------------------
# The paper's LMI point (eq 30, 52) under the two readings
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("name", "a12", "Y", "R"), PAPER_POINTS)
def test_paper_point_is_feasible_under_congruence_X_is_P_inverse(name, a12, Y, R):
    check = check_lmi(0.0, a12, PAPER_X, Y, PAPER_ALPHA2, PAPER_EPSILON)
    print(f"\n[{name}] convex form X = P^-1: eigenvalues {check.eigenvalues}")
    top_left = 2.0 * (-a12 * Y) + PAPER_ALPHA2 * PAPER_X
    expected = _eig2(top_left, 1.0, -PAPER_EPSILON)
    np.testing.assert_allclose(check.eigenvalues, expected, rtol=1e-9)
    assert check.feasible, f"eigenvalues {check.eigenvalues}"
    assert check.max_eigenvalue < -1e-6, f"eigenvalues {check.eigenvalues}"
    assert check.x_min_eigenvalue == pytest.approx(PAPER_X)
    # P = X^-1 in the printed bilinear form is congruent, so it must agree
    bilinear = check_bilinear(0.0, a12, 1.0 / PAPER_X, R, PAPER_ALPHA2, PAPER_EPSILON)
    print(f"[{name}] bilinear form with P = 1/X: eigenvalues {bilinear.eigenvalues}")
    assert bilinear.feasible, f"eigenvalues {bilinear.eigenvalues}"


@pytest.mark.parametrize(("name", "a12", "Y", "R"), PAPER_POINTS)
def test_paper_point_fails_under_reading_X_is_P(name, a12, Y, R):
    check = check_bilinear(0.0, a12, PAPER_X, R, PAPER_ALPHA2, PAPER_EPSILON)
    print(f"\n[{name}] bilinear form with P = X = {PAPER_X}: eigenvalues {check.eigenvalues}")
    a = 2.0 * PAPER_X * (0.0 - a12 * R) + PAPER_ALPHA2 * PAPER_X
    np.testing.assert_allclose(check.eigenvalues, _eig2(a, PAPER_X, -PAPER_EPSILON), rtol=1e-9)
    assert not check.feasible, f"eigenvalues {check.eigenvalues}"
    assert check.max_eigenvalue > 1e3, f"eigenvalues {check.eigenvalues}"


def test_wrong_A12_from_printed_A_makes_the_paper_point_infeasible():
    # with the printed (swapped) 𝒜_z = [[0, -1], [0, 0]] the z point has a pole at -167
    # and passes, but with the printed 𝒜_h the angle point (-0.01 * 1.674) fails.
    check = check_lmi(0.0, PRINTED_A_H[0, 1], PAPER_X, PAPER_Y_ANGLES, PAPER_ALPHA2, PAPER_EPSILON)
    print(f"\n[angles with printed A_h] eigenvalues {check.eigenvalues}")
    assert not check.feasible
    check_z = check_lmi(0.0, PRINTED_A_Z[0, 1], PAPER_X, PAPER_Y_Z, PAPER_ALPHA2, PAPER_EPSILON)
    print(f"[z with printed A_z] eigenvalues {check_z.eigenvalues}")
    assert check_z.feasible


@settings(max_examples=30, deadline=None)
@given(
    p=arrays(float, (2, 2), elements=st.floats(-2, 2, allow_nan=False, allow_subnormal=False)),
    R=arrays(float, (1, 2), elements=st.floats(-5, 5, allow_nan=False, allow_subnormal=False)),
    a11=arrays(float, (2, 2), elements=st.floats(-2, 2, allow_nan=False, allow_subnormal=False)),
    alpha2=st.floats(0.01, 3.0),
    epsilon=st.floats(0.01, 10.0),
)
def test_bilinear_and_convex_forms_have_the_same_inertia(p, R, a11, alpha2, epsilon):
    P = p @ p.T + 0.1 * np.eye(2)
    A12 = np.array([[0.3], [-1.0]])
    X = np.linalg.inv(P)
    W = bilinear_lmi_matrix(a11, A12, P, R, alpha2, epsilon)
    L = lmi_matrix(a11, A12, X, R @ X, alpha2, epsilon)
    ew, el = np.linalg.eigvalsh(W), np.linalg.eigvalsh(L)
    tol_w = 1e-9 * np.max(np.abs(ew))
    tol_l = 1e-9 * np.max(np.abs(el))
    assume(np.min(np.abs(ew)) > tol_w and np.min(np.abs(el)) > tol_l)
    assert np.sum(ew > 0) == np.sum(el > 0), f"{ew} vs {el}"  # Sylvester's law of inertia


# ---------------------------------------------------------------------------------------------
# Eq 38 with R fixed at the paper's value: optimum X vs printed X
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("name", "a12", "Y", "R"), PAPER_POINTS)
def test_optimum_X_for_paper_R_is_the_closed_form_end_point(name, a12, Y, R):
    x_min = scalar_fixed_R_X_min(0.0, a12, R, PAPER_ALPHA2, PAPER_EPSILON)
    design = optimal_X_for_fixed_R(0.0, a12, R, PAPER_ALPHA2, PAPER_EPSILON)
    x_opt = float(design.X[0, 0])
    b_opt = design.ultimate_bound(1.0)
    b_paper = ultimate_bound(PAPER_X, PAPER_EPSILON, PAPER_ALPHA2, 1.0)
    print(
        f"\n[{name}] R = {R}: optimum X = {x_opt:.6g} (closed form {x_min:.6g}), paper X = "
        f"{PAPER_X:.6g}; bound per unit zeta_bar: optimum {b_opt:.5f}, paper {b_paper:.5f}; "
        f"LMI max eigenvalue at optimum {design.lmi_max_eigenvalue:.3g}"
    )
    # closed form: X >= 1/(ε(2 𝒜12 R - α2)) for 𝒜11 = 0
    assert x_min == pytest.approx(1.0 / (PAPER_EPSILON * (2.0 * a12 * R - PAPER_ALPHA2)))
    assert x_opt == pytest.approx(x_min, rel=1e-4)
    np.testing.assert_allclose(design.R, [[R]])
    np.testing.assert_allclose(design.Y, design.R @ design.X, rtol=1e-12)
    assert design.lmi_max_eigenvalue <= 1e-9
    assert check_lmi(0.0, a12, design.X, design.Y, PAPER_ALPHA2, PAPER_EPSILON).feasible
    # the printed X is feasible but not the extreme point; the optimum is at least as good
    assert x_min < PAPER_X
    assert check_lmi(0.0, a12, PAPER_X, R * PAPER_X, PAPER_ALPHA2, PAPER_EPSILON).feasible
    below = check_lmi(0.0, a12, x_min * (1 - 1e-3), R * x_min * (1 - 1e-3), 0.35, PAPER_EPSILON)
    assert not below.feasible, f"just below the end point: eigenvalues {below.eigenvalues}"
    assert b_opt <= b_paper
    assert b_opt == pytest.approx(
        1.0 / math.sqrt(PAPER_ALPHA2 * (2 * a12 * R - PAPER_ALPHA2)), 1e-5
    )


def test_alpha2_search_with_fixed_R_finds_the_scalar_optimum():
    # bound² ∝ 1/(α2 (2c - α2)) with c = 𝒜12 R = 1.674: minimum at α2 = c, bound = 1/c
    design = design_lmi(0.0, -1.0, R_fixed=PAPER_R_ANGLES)
    c = -PAPER_R_ANGLES
    print(
        f"\nR fixed, α2 searched: α2 = {design.alpha2:.5f}, bound/zeta_bar = "
        f"{design.ultimate_bound(1.0):.5f} (closed form {1 / c:.5f})"
    )
    assert design.alpha2 == pytest.approx(c, rel=1e-3)
    assert design.ultimate_bound(1.0) == pytest.approx(1.0 / c, rel=1e-4)
    assert design.objective == pytest.approx(1.0 / c**2, rel=1e-4)


# ---------------------------------------------------------------------------------------------
# Design with a pole bound
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("a12", [-1.0, -0.01, 0.5])
@pytest.mark.parametrize("h", [0.5, 2.0, 5.0])
def test_scalar_design_with_pole_bound_matches_closed_form(a12, h):
    design = design_lmi(0.0, a12, pole_bound=h)
    print(
        f"\na12 = {a12}, pole bound {h}: R = {design.R[0, 0]:.6g}, X = {design.X[0, 0]:.6g}, "
        f"α2 = {design.alpha2:.4g}, time {1e3 * design.solve_time_s:.1f} ms"
    )
    # optimum: pole at -h (R = h/𝒜12), α2 = h, ε X = 1/(2h - α2) = 1/h, objective 1/h²
    assert design.R[0, 0] == pytest.approx(h / a12, rel=1e-4)
    assert design.alpha2 == pytest.approx(h, rel=1e-3)
    assert design.X[0, 0] == pytest.approx(1.0 / (PAPER_EPSILON * h), rel=1e-4)
    assert design.objective == pytest.approx(1.0 / h**2, rel=1e-4)
    assert design.status in ("optimal", "optimal_inaccurate")
    np.testing.assert_allclose(design.P @ design.X, [[1.0]], rtol=1e-12)
    np.testing.assert_allclose(design.closed_loop_eigenvalues, [-h], rtol=1e-4)


def test_epsilon_is_a_gauge_of_the_design():
    d1 = design_lmi(0.0, -1.0, pole_bound=2.0, alpha2=1.0, epsilon=1.0)
    d2 = design_lmi(0.0, -1.0, pole_bound=2.0, alpha2=1.0, epsilon=PAPER_EPSILON)
    np.testing.assert_allclose(d1.R, d2.R, rtol=1e-5)
    np.testing.assert_allclose(d1.X, d2.X * PAPER_EPSILON, rtol=1e-5)
    assert d1.objective == pytest.approx(d2.objective, rel=1e-5)
    assert d1.ultimate_bound(0.3) == pytest.approx(d2.ultimate_bound(0.3), rel=1e-5)


def _controllable(A11: np.ndarray, A12: np.ndarray) -> float:
    """Smallest singular value of the normalised controllability matrix of (A11, A12)."""
    r = A11.shape[0]
    blocks = [A12]
    for _ in range(r - 1):
        blocks.append(A11 @ blocks[-1])
    C = np.hstack(blocks)
    s = np.linalg.svd(C, compute_uv=False)
    return s[-1] / max(1.0, s[0]) if s.size >= r else 0.0


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    dims=st.integers(2, 6).flatmap(lambda n: st.tuples(st.just(n), st.integers(1, min(2, n - 1)))),
    seed=st.integers(0, 2**32 - 1),
    scale=st.sampled_from([0.3, 1.0, 2.0]),
)
def test_random_system_design_satisfies_the_lmi_and_pole_bound(dims, seed, scale):
    n, m = dims
    rng = np.random.default_rng(seed)
    A = scale * rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    assume(np.linalg.svd(B, compute_uv=False)[-1] > 0.1)
    ts = split_system(A, B, transformation_matrix(A, B), m)
    assume(_controllable(ts.A11, ts.A12) > 0.05)
    h = 4.0
    design = design_lmi(ts.A11, ts.A12, pole_bound=h)
    check = check_lmi(ts.A11, ts.A12, design.X, design.Y, design.alpha2, design.epsilon)
    poles = np.linalg.eigvals(ts.A11 - ts.A12 @ design.R)
    info = (
        f"n={n} m={m} α2={design.alpha2:.3g} LMI eigenvalues {check.eigenvalues} "
        f"X eigenvalues {np.linalg.eigvalsh(design.X)} poles {poles}"
    )
    assert np.linalg.eigvalsh(design.X)[0] > 0.0, info
    assert check.max_eigenvalue <= 1e-9, info
    assert check.feasible, info
    assert design.lmi_max_eigenvalue == pytest.approx(check.max_eigenvalue, abs=1e-12)
    assert is_hurwitz(poles), info
    assert np.all(poles.real < -design.alpha2 / 2 + 1e-6), info  # implied by the LMI
    assert np.all(poles.real >= -h * (1 + 1e-6) - 1e-6), info  # the pole bound
    np.testing.assert_allclose(design.R @ design.X, design.Y, atol=1e-8 * np.abs(design.Y).max())
    lam = np.linalg.eigvalsh(design.epsilon * design.X)[-1]
    assert design.objective == pytest.approx(lam / design.alpha2, rel=1e-9)


# ---------------------------------------------------------------------------------------------
# Infeasible and invalid designs
# ---------------------------------------------------------------------------------------------


def test_impossible_pole_bound_raises_design_error_with_status():
    # the LMI needs Re λ < -α2/2 = -0.5, the pole bound asks Re λ >= -0.2
    with pytest.raises(DesignError, match="infeasible") as info:
        design_lmi(0.0, -1.0, alpha2=1.0, pole_bound=0.2)
    assert info.value.status is not None and "infeasible" in info.value.status
    print(f"\n{info.value}")


def test_uncontrollable_unstable_A11_raises_design_error():
    with pytest.raises(DesignError, match="solver status") as info:
        design_lmi(np.array([[1.0]]), np.array([[0.0]]), pole_bound=3.0)
    assert "infeasible" in str(info.value)
    with pytest.raises(DesignError, match="infeasible"):
        design_lmi(np.diag([1.0, -1.0]), np.array([[0.0], [1.0]]), pole_bound=3.0)


def test_destabilising_fixed_R_raises_design_error():
    with pytest.raises(DesignError, match="infeasible"):
        design_lmi(0.0, -1.0, R_fixed=+1.674)  # pole at +1.674
    assert scalar_fixed_R_X_min(0.0, -1.0, 1.674, 0.35, PAPER_EPSILON) == math.inf


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(alpha2=-0.35, pole_bound=2.0), "alpha2"),
        (dict(alpha2=0.0, pole_bound=2.0), "alpha2"),
        (dict(alpha2_grid=[0.1, -0.2], pole_bound=2.0), "alpha2_grid"),
        (dict(alpha2=0.3, alpha2_grid=[0.3], pole_bound=2.0), "alpha2_grid"),
        (dict(), "pole_bound"),
        (dict(pole_bound=-1.0), "pole_bound"),
        (dict(pole_bound=1.0, epsilon=0.0), "epsilon"),
        (dict(R_fixed=np.ones((1, 2))), "R_fixed"),
    ],
)
def test_invalid_design_input_names_the_field(kwargs, field):
    with pytest.raises(ConfigError) as info:
        design_lmi(0.0, -1.0, **kwargs)
    assert info.value.field == field


def test_check_lmi_validates_shapes_and_symmetry():
    with pytest.raises(ConfigError, match="symmetric"):
        check_lmi(np.zeros((2, 2)), np.ones((2, 1)), [[1.0, 2.0], [0.0, 1.0]], [[0, 0]], 1, 1)
    with pytest.raises(ConfigError, match="shape"):
        check_lmi(np.zeros((2, 2)), np.ones((2, 1)), np.eye(2), [[0, 0, 0]], 1, 1)


# ---------------------------------------------------------------------------------------------
# Surface filter (eq 36-37)
# ---------------------------------------------------------------------------------------------


@settings(max_examples=50, deadline=None)
@given(
    wn=st.floats(0.01, 500.0),
    zeta=st.floats(0.05, 20.0).filter(lambda z: abs(z - 1.0) > 1e-3),
    K3=st.floats(1e-3, 10.0),
)
def test_surface_gains_roundtrip_through_roots(wn, zeta, K3):
    gains = surface_gains(wn, zeta, K3)
    roots = surface_roots(*gains)
    wn_back = math.sqrt(float(np.real(np.prod(roots))))
    zeta_back = -float(np.real(np.sum(roots))) / (2.0 * wn_back)
    assert wn_back == pytest.approx(wn, rel=1e-6)
    assert zeta_back == pytest.approx(zeta, rel=1e-6)
    assert gains.K3 == K3
    assert is_hurwitz(roots)


def test_paper_surface_roots_are_hurwitz():
    expected = {
        "z": [-0.82925532 - 0.74918074j, -0.82925532 + 0.74918074j],
        "psi": [-0.82925532 - 0.74918074j, -0.82925532 + 0.74918074j],
        "phi": [-165.47368171, -0.37738212],
        "theta": [-41.31160551, -0.15116045],
    }
    for name, gains in PAPER_SURFACE_GAINS.items():
        roots = surface_roots(*gains)
        print(f"\n[{name}] K = {tuple(gains)}: roots of K3 s^2 + K1 s + K2 = {roots}")
        key = np.lexsort((roots.imag, roots.real))
        want = np.array(expected[name])
        want = want[np.lexsort((want.imag, want.real))]
        np.testing.assert_allclose(roots[key], want, rtol=1e-7)
        assert is_hurwitz(roots)
    assert not is_hurwitz(surface_roots(1.0, -1.0, 1.0))
    assert not is_hurwitz([-1.0, 0.0])


# ---------------------------------------------------------------------------------------------
# Bounds (eq 17-29, 31-34)
# ---------------------------------------------------------------------------------------------


def test_ultimate_bound_hand_computed():
    # b = ζ̄ sqrt(λmax(εX)/α2) = 3 sqrt(0.01 * 4 / 0.25) = 1.2
    assert ultimate_bound(4.0, 0.01, 0.25, 3.0) == pytest.approx(1.2, rel=1e-14)
    assert ultimate_bound(np.diag([1.0, 4.0]), 0.01, 0.25, 3.0) == pytest.approx(1.2, rel=1e-14)
    assert ultimate_bound(PAPER_X, PAPER_EPSILON, PAPER_ALPHA2, 1.0) == pytest.approx(
        math.sqrt(2.9e-5 * 1.319e4 / 0.35)
    )
    with pytest.raises(ConfigError, match="positive definite"):
        ultimate_bound(-np.eye(2), 0.01, 0.25, 3.0)


def test_reach_time_hand_computed():
    assert reach_time([3.0, 4.0], 2.0) == pytest.approx(2.5)
    assert reach_time(-0.7, 0.35) == pytest.approx(2.0)
    with pytest.raises(ConfigError, match="alpha1"):
        reach_time([1.0], 0.0)


def test_reaching_rho_hand_computed():
    # M4 = 0.5 [0, 1.5] + 2 [-3, 1] = [-6, 2.75];  M5 = 0.5 [-3, 1] = [-1.5, 0.5]
    rho = reaching_rho(2.0, 0.5, -3.0, 0.0, 1.5, 0.1, 0.2, 0.4)
    expected = 0.1 + math.sqrt(36 + 2.75**2) * 0.2 + math.sqrt(1.5**2 + 0.5**2) * 0.4
    np.testing.assert_allclose(rho, [expected], rtol=1e-14)
    # two inputs, r = 1: M4 = K3 [Q1 Q2] + K1 [R I]
    K1, K3 = np.array([1.0, 2.0]), np.array([0.5, 0.25])
    R, Q1, Q2 = np.array([[1.0], [-2.0]]), np.array([[0.5], [0.0]]), np.eye(2)
    M4 = np.diag(K3) @ np.hstack([Q1, Q2]) + np.diag(K1) @ np.hstack([R, np.eye(2)])
    M5 = np.diag(K3) @ np.hstack([R, np.eye(2)])
    want = 1.0 + np.linalg.svd(M4)[1][0] * 0.3 + np.linalg.svd(M5)[1][0] * 0.7
    np.testing.assert_allclose(reaching_rho(K1, K3, R, Q1, Q2, 1.0, 0.3, 0.7), [want, want])


def test_disturbance_bounds_transformed():
    d3, d4 = disturbance_bounds_transformed(paper_transformation("z"), 0.1, 0.33)
    assert (d3, d4) == (pytest.approx(10.0), pytest.approx(33.0))
    d3, d4 = disturbance_bounds_transformed(paper_transformation("phi"), 0.05, 0.627)
    assert (d3, d4) == (pytest.approx(0.05), pytest.approx(0.627))
    # a non-normal T: its eigenvalues are 1, but ||T ξ|| reaches ||T||₂ ||ξ|| ≈ 10.1 ||ξ||
    T = np.array([[1.0, 10.0], [0.0, 1.0]])
    worst = np.linalg.svd(T)[2][0]
    d3, _ = disturbance_bounds_transformed(T, 1.0, 1.0)
    assert np.linalg.norm(T @ worst) == pytest.approx(d3)
    assert d3 > np.max(np.abs(np.linalg.eigvals(T))) * 10


def test_zeta_bound_hand_computed():
    K1, K2, K3, R, Q2, A12, d3, d4, rho = 2.0, 4.0, 0.5, -3.0, 1.5, -0.5, 0.2, 0.4, 1.0
    out = zeta_bound(K1, K2, K3, R, 0.0, Q2, A12, d3, d4, rho)
    M1 = math.sqrt(10.0)
    M3 = 1.5
    M2 = (M1 * d3 + M3 * d4) * K3 + rho
    delta6 = (1.0 / K2) * (K1 * M1 * d3 + M2)
    assert (out.M1, out.M3) == (pytest.approx(M1), pytest.approx(M3))
    assert out.M2 == pytest.approx(M2)
    assert out.delta6 == pytest.approx(delta6)
    assert out.zeta_bar == pytest.approx(delta6 * 0.5 + d3)
    derived = zeta_bound(K1, K2, K3, R, 0.0, Q2, A12, d3, d4, rho, m2_form="derived")
    assert derived.M2 == pytest.approx((M3 * d3 + M1 * d4) * K3 + rho)
