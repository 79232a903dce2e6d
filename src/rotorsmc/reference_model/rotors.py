"""The rotor stage written for reading: allocation, motor lag, rotor failure, produced wrench.

Between the controller and the plant, when a scenario has ``[rotors]``
(:class:`rotorsmc.rotors.config.RotorConfig`), the commanded wrench
``w = (u_z, τφ, τθ, τψ)`` (N, N m, N m, N m) goes through four steps (:func:`rotor_stage`):

1. **Allocation** (:func:`allocate`): rotor thrust commands ``f`` (N) with ``B f = w`` and
   ``f_min <= f_i <= f_max,i``, where ``B`` (4 x n) is the effectiveness matrix the
   allocator believes in (:func:`believed_effectiveness`). Of all such thrusts it takes the
   ones of least Euclidean norm. When no thrusts within the limits produce ``w`` (``w`` is
   outside the *attainable set*, :class:`AttainableSet`), the allocation is *saturated*: it
   gives up parts of ``w`` in the order of the configured priority (:func:`desaturated_wrench`)
   and allocates the nearest attainable wrench so found.
2. **Motor lag** (:func:`motor_thrust_rates`): with motor dynamics each rotor's thrust is a
   state of the closed loop that follows its command, ``ḟ = (f_cmd - f) / τ_m``, clipped to
   the rate limit; without, the thrust is the command.
3. **Failure** (:func:`rotor_health`): a failed rotor produces ``remaining_fraction`` of its
   thrust from the failure time on.
4. **Produced wrench** (:func:`produced_wrench`): the real vehicle's (healthy) ``B`` times
   the actual thrusts; that is what the plant receives. In the ideal mode
   (``RotorConfig.ideal``) the plant receives the commanded wrench unchanged and the stage
   only reports the thrusts (the allocation, after the failure, without motor lag).

This module is the readable twin of the compiled stage
(:func:`rotorsmc.compiled.rotors.rotor_stage` and :func:`rotorsmc.compiled.rotors.allocate`). It
uses the geometry's Python-level matrices, plain numpy and scipy, and no precomputed tables.

Tolerances
----------
The compiled allocator decides "within the limits" and "attainable" with a slack of
:data:`THRUST_SLACK` = 1e-10 N on the thrust limits; this model uses the same slack, in the
same places, so the two agree on which branch a wrench takes except for wrenches within about
1e-10 N of the boundary of the attainable set. Where they take the same branch they compute
the same mathematical object (the unique minimum-norm thrusts of the same wrench) by
different algorithms (vertex enumeration there, the attainable set's facets and a small
active set here), so they agree to rounding plus the 1e-12 N rounding slack of
:data:`ROUNDING_SLACK` (about 1e-11 N), and to about 1e-9 N where the answer is decided by the
slack itself. tests/test_reference_rotors.py holds the two together and lists where the
compiled allocator is known to differ.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from rotorsmc.rotors.allocation import Priority
from rotorsmc.rotors.config import PRIORITIES
from rotorsmc.rotors.geometry import effectiveness_matrix, failed_effectiveness_matrix

if TYPE_CHECKING:
    from rotorsmc.rotors.config import RotorConfig
    from rotorsmc.vehicle import Vehicle

__all__ = [
    "ROUNDING_SLACK",
    "THRUST_SLACK",
    "Allocation",
    "AllocationProblem",
    "AttainableSet",
    "RotorStageOutput",
    "ThrustLimits",
    "allocate",
    "allocation_problem",
    "allocator_informed",
    "believed_effectiveness",
    "desaturated_wrench",
    "exact_wrench",
    "has_motor_state",
    "largest_fraction",
    "minimum_norm_thrusts",
    "motor_thrust_rates",
    "nearest_attainable_on_line",
    "nearest_thrust",
    "produced_wrench",
    "pseudo_inverse_thrusts",
    "real_effectiveness",
    "rotor_health",
    "rotor_stage",
    "stage_from_commands",
]

THRUST_SLACK = 1e-10
"""N. A thrust within this of a limit counts as within it: for accepting the pseudo-inverse
thrusts and for deciding that a wrench is attainable (the compiled allocator's slack)."""
ROUNDING_SLACK = 1e-12
"""N. Slack on the limits when locating the edge of the attainable set along a line, so that a
wrench exactly on the edge is not lost to rounding."""
RESIDUAL_RTOL = 1e-9
"""The pseudo-inverse thrusts must reproduce the command to this, relative to max(1, |w|_∞)
(they always do when B has rank 4; this matters only for a rank-deficient B)."""
THRUST_SEARCH_RANGE = 1e9
"""N. Half-width of the range searched for the nearest attainable u_z."""
STEP_TOL = 1e-12
"""N. An active-set step shorter than this counts as zero (the subproblem is solved)."""
MULTIPLIER_TOL = 1e-10
"""N. A pinned rotor whose multiplier is below -this is released (it wants to move inside)."""

UZ, ROLL, PITCH, YAW = range(4)
"""Indices of the wrench (u_z, τφ, τθ, τψ)."""
NO_DIRECTION = np.zeros(4)


def vec(*values: float) -> np.ndarray:
    """A wrench (u_z, τφ, τθ, τψ) as an array."""
    return np.array(values, dtype=float)


# --------------------------------------------------------------------------------------------
# Thrust limits and the attainable set
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ThrustLimits:
    """Per-rotor thrust limits ``lower <= f_i <= upper[i]``, N."""

    lower: float
    upper: np.ndarray

    def clip(self, thrusts: np.ndarray) -> np.ndarray:
        """Thrusts clipped into the limits, N."""
        return np.minimum(np.maximum(thrusts, self.lower), self.upper)

    def contain(self, thrusts: np.ndarray, slack: float) -> bool:
        """Whether every thrust is within its limits widened by ``slack`` N."""
        return bool(np.all(thrusts >= self.lower - slack) and np.all(thrusts <= self.upper + slack))


@dataclass(frozen=True, eq=False)
class AttainableSet:
    """The wrenches ``B f`` that thrusts within the limits produce: a zonotope in R⁴.

    It is the sum of the segments ``{f_i b_i : f_min <= f_i <= f_max,i}`` of the columns
    ``b_i`` of ``B``. Each facet of such a set is parallel to three linearly independent
    columns, so for each triple of columns with normal ``c`` (orthogonal to the three, unit
    length) the set lies between the two parallel planes ::

        low(c) = Σ_i min(c·b_i f_min, c·b_i f_max,i)  <=  c·w  <=  Σ_i max(...) = high(c)

    and it is exactly the intersection of these slabs (the "attainable moment set" of control
    allocation). A slack of ``ε`` N on the thrust limits moves both planes out by
    ``ε spread(c)`` with ``spread(c) = max_i |c·b_i|``: one rotor's limit moved by ``ε`` (the
    compiled allocator puts its slack on the thrusts it solves for, not on those it holds at
    a limit; summing over all rotors instead changes nothing but wrenches within ~1e-10 N of
    the boundary).

    Requires ``B`` of rank 4 (see :class:`AllocationProblem`).
    """

    normals: np.ndarray  # (m, 4) unit facet normals, one per triple of columns
    low: np.ndarray  # (m,)
    high: np.ndarray  # (m,)
    spread: np.ndarray  # (m,) max_i |c·b_i|

    @classmethod
    def of(cls, effectiveness: np.ndarray, limits: ThrustLimits) -> AttainableSet:
        """The attainable set of the 4 x n matrix ``effectiveness`` within ``limits``."""
        n = effectiveness.shape[1]
        normals = []
        for triple in itertools.combinations(range(n), 3):
            # the right singular vector of the smallest singular value is orthogonal to the
            # three columns (any unit vector orthogonal to them gives a valid slab)
            _, _, vt = np.linalg.svd(effectiveness[:, list(triple)].T)
            normals.append(vt[-1])
        c = np.array(normals)
        along = c @ effectiveness  # (m, n): c·b_i
        at_lower = along * limits.lower
        at_upper = along * limits.upper
        return cls(
            normals=c,
            low=np.minimum(at_lower, at_upper).sum(axis=1),
            high=np.maximum(at_lower, at_upper).sum(axis=1),
            spread=np.abs(along).max(axis=1),
        )

    def line_interval(
        self,
        origin: np.ndarray,
        direction: np.ndarray,
        s_range: tuple[float, float],
        slack: float,
    ) -> tuple[float, float] | None:
        """The ``s`` in ``s_range`` with ``origin + s direction`` attainable, or None if none.

        Attainable with the thrust limits widened by ``slack`` N (see the class docstring).
        The set is convex, so these ``s`` form an interval ``(s_lo, s_hi)``: each slab bounds
        ``s`` on both sides, or on none when the line is parallel to it.
        """
        s_lo, s_hi = s_range
        low = self.low - slack * self.spread
        high = self.high + slack * self.spread
        at_origin = self.normals @ origin
        rate = self.normals @ direction
        parallel = rate == 0.0
        if np.any(parallel & ((at_origin < low) | (at_origin > high))):
            return None  # the line runs outside a slab, parallel to it
        crossing = ~parallel
        with np.errstate(over="ignore"):  # a nearly parallel slab bounds s at ±inf: no bound
            t_low = (low[crossing] - at_origin[crossing]) / rate[crossing]
            t_high = (high[crossing] - at_origin[crossing]) / rate[crossing]
        if t_low.size:
            s_lo = max(s_lo, float(np.max(np.minimum(t_low, t_high))))
            s_hi = min(s_hi, float(np.min(np.maximum(t_low, t_high))))
        return (s_lo, s_hi) if s_lo <= s_hi else None


# --------------------------------------------------------------------------------------------
# Allocation
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class AllocationProblem:
    """What the allocator knows: the matrix it believes in, the limits, the priority.

    ``attainable`` is None when ``effectiveness`` has rank < 4 (a quadrotor told that a rotor
    is dead): no four rotors produce an arbitrary wrench, and the allocator cannot desaturate.
    """

    effectiveness: np.ndarray  # (4, n), N -> (N, N m, N m, N m)
    pseudo_inverse: np.ndarray  # (n, 4)
    limits: ThrustLimits
    priority: Priority
    attainable: AttainableSet | None

    @classmethod
    def of(
        cls, effectiveness: np.ndarray, limits: ThrustLimits, priority: Priority
    ) -> AllocationProblem:
        """The problem of allocating with ``effectiveness`` (4 x n) within ``limits``."""
        full_rank = np.linalg.matrix_rank(effectiveness) == 4
        return cls(
            effectiveness=effectiveness,
            pseudo_inverse=np.linalg.pinv(effectiveness),
            limits=limits,
            priority=Priority(priority),
            attainable=AttainableSet.of(effectiveness, limits) if full_rank else None,
        )


@dataclass(frozen=True, eq=False)
class Allocation:
    """Rotor thrust commands (n,), N, within the limits, and whether the command saturated."""

    thrusts: np.ndarray
    saturated: bool


def pseudo_inverse_thrusts(problem: AllocationProblem, wrench: np.ndarray) -> np.ndarray | None:
    """``B⁺ w``, N: the least-norm thrusts producing ``w`` if the limits are ignored.

    Returned when they are within the limits (to :data:`THRUST_SLACK`) and reproduce ``w``
    (to :data:`RESIDUAL_RTOL`); they are then also the least-norm thrusts within the limits.
    None otherwise.
    """
    thrusts = problem.pseudo_inverse @ wrench
    if not problem.limits.contain(thrusts, THRUST_SLACK):
        return None
    residual = np.max(np.abs(problem.effectiveness @ thrusts - wrench))
    if residual > RESIDUAL_RTOL * max(1.0, float(np.max(np.abs(wrench)))):
        return None
    return thrusts


def nearest_attainable_on_line(
    problem: AllocationProblem,
    origin: np.ndarray,
    direction: np.ndarray,
    s_range: tuple[float, float],
    target: float,
) -> np.ndarray | None:
    """The attainable wrench ``origin + s direction``, ``s`` in ``s_range``, nearest ``target``.

    In LP terms: the attainable ``s`` are those for which ``B f = origin + s direction`` has a
    solution ``f`` within the limits; they form an interval (the LP's min and max of ``s``),
    and the answer is ``target`` clipped into it. The interval is taken with the exact limits
    (:data:`ROUNDING_SLACK`) when that one is not empty, else with the limits widened by
    :data:`THRUST_SLACK`. None when no ``s`` is attainable. Wrenches in N and N m.
    """
    if problem.attainable is None:
        return None
    for slack in (ROUNDING_SLACK, THRUST_SLACK):
        interval = problem.attainable.line_interval(origin, direction, s_range, slack)
        if interval is not None:
            s = min(max(target, interval[0]), interval[1])
            return origin + s * direction
    return None


def exact_wrench(problem: AllocationProblem, wrench: np.ndarray) -> np.ndarray | None:
    """``w`` itself if it is attainable (within :data:`THRUST_SLACK`), else None."""
    return nearest_attainable_on_line(problem, wrench, NO_DIRECTION, (0.0, 0.0), 0.0)


def largest_fraction(
    problem: AllocationProblem, kept: np.ndarray, scaled: np.ndarray
) -> np.ndarray | None:
    """``kept + s scaled`` with the largest attainable ``s`` in [0, 1], or None if none."""
    return nearest_attainable_on_line(problem, kept, scaled, (0.0, 1.0), 1.0)


def nearest_thrust(problem: AllocationProblem, wrench: np.ndarray) -> np.ndarray | None:
    """``w`` with ``u_z`` moved to the nearest attainable value, torques kept; None if none."""
    return nearest_attainable_on_line(
        problem,
        wrench,
        np.array([1.0, 0.0, 0.0, 0.0]),
        (-THRUST_SEARCH_RANGE, THRUST_SEARCH_RANGE),
        0.0,
    )


def desaturated_wrench(
    problem: AllocationProblem, wrench: np.ndarray
) -> tuple[np.ndarray, bool] | None:
    """The attainable wrench the allocator settles for, and whether it had to give up any.

    ``(w, False)`` when ``w`` is attainable. Otherwise, with ``(u_z, τφ, τθ, τψ) = w``, the
    first attainable one of, in this order (``True``: saturated):

    - yaw first: ``(u_z, τφ, τθ, s τψ)`` with the largest ``s`` in [0, 1];
    - ``Priority.THRUST``: ``(u_z, s τφ, s τθ, 0)`` with the largest ``s`` in [0, 1]; then
      ``(u_z', 0, 0, 0)`` with ``u_z'`` the attainable zero-torque thrust nearest ``u_z``;
    - ``Priority.ATTITUDE``: ``(u_z', τφ, τθ, 0)`` with ``u_z'`` the attainable thrust nearest
      ``u_z`` (roll and pitch kept); then ``(u_z'', s τφ, s τθ, 0)`` with the largest ``s``
      in [0, 1], where ``u_z''`` is the thrust that the least-norm thrusts of the nearest
      attainable zero-torque ``(u_z', 0, 0, 0)`` really produce.

    None when none of these is attainable (a rank-deficient ``B``, or a failed layout that
    cannot produce a zero torque).
    """
    uz, roll, pitch, yaw = wrench
    exact = exact_wrench(problem, wrench)
    if exact is not None:
        return exact, False
    kept = largest_fraction(problem, vec(uz, roll, pitch, 0), vec(0, 0, 0, yaw))
    if kept is None and problem.priority == Priority.THRUST:
        kept = largest_fraction(problem, vec(uz, 0, 0, 0), vec(0, roll, pitch, 0))
        if kept is None:
            kept = nearest_thrust(problem, vec(uz, 0, 0, 0))
    elif kept is None:  # Priority.ATTITUDE
        kept = nearest_thrust(problem, vec(uz, roll, pitch, 0))
        if kept is None:
            kept = roll_pitch_at_nearest_level_thrust(problem, uz, roll, pitch)
    return None if kept is None else (kept, True)


def roll_pitch_at_nearest_level_thrust(
    problem: AllocationProblem, uz: float, roll: float, pitch: float
) -> np.ndarray | None:
    """Last step of ``Priority.ATTITUDE``: the largest fraction of ``(τφ, τθ)`` at the nearest
    attainable zero-torque thrust (the one its thrusts really produce, so that the line starts
    attainable). N and N m; None if no zero-torque thrust is attainable."""
    level = nearest_thrust(problem, vec(uz, 0, 0, 0))
    if level is None:
        return None
    reached = problem.effectiveness[UZ] @ problem.limits.clip(minimum_norm_thrusts(problem, level))
    return largest_fraction(problem, vec(reached, 0, 0, 0), vec(0, roll, pitch, 0))


def minimum_norm_thrusts(problem: AllocationProblem, wrench: np.ndarray) -> np.ndarray:
    """The thrusts of least Euclidean norm that produce ``w`` within the limits, N.

    Solves the strictly convex quadratic programme (one solution) ::

        min ½ |f|²   subject to   B f = w,   f_min <= f_i <= f_max,i

    by the primal active-set method (Nocedal & Wright, Algorithm 16.3). It starts from thrusts
    within the limits that produce ``w`` (bounded least squares: ``min |B f - w|`` within the
    limits, zero when ``w`` is attainable; when ``w`` is attainable only to the slack, the
    wrench they produce, less than 1e-10 N away, is the one solved for), with every rotor free.
    A rotor is pinned at a limit when a step runs into it and released when its Lagrange
    multiplier shows the norm falls by moving it inside. The pinned rotors' bounds and
    ``B f = w`` stay linearly independent (a step only runs into a rotor it moves), so the free
    columns always have rank 4.
    """
    b, limits = problem.effectiveness, problem.limits
    n = b.shape[1]
    asked = wrench
    from scipy.optimize import lsq_linear  # here: scipy.optimize costs ~0.35 s to import

    start = lsq_linear(b, wrench, bounds=(limits.lower, limits.upper), method="bvls")
    f = limits.clip(start.x)
    wrench = b @ f
    pinned = np.zeros(n)  # -1 at the lower limit, +1 at the upper one, 0 free
    for _ in range(20 * n):
        free = pinned == 0.0
        # least-norm thrusts with the pinned ones held: f_free = B_freeᵀ λ producing the rest
        rest = wrench - b[:, ~free] @ f[~free]
        gram = b[:, free] @ b[:, free].T
        lam = np.linalg.solve(gram, rest)
        target = b.T @ lam
        step = np.where(free, target - f, 0.0)
        # A step below the rounding of this solve (STEP_TOL times the conditioning) is zero:
        # taking it would pin a rotor at a degenerate vertex on noise and cycle.
        if np.max(np.abs(step)) <= STEP_TOL * max(1.0, np.linalg.cond(gram)):
            # optimal if no pinned rotor would rather move inside (multipliers >= 0)
            multipliers = pinned * (target - f)
            worst = int(np.argmin(np.where(free, np.inf, multipliers)))
            if free[worst] or multipliers[worst] >= -MULTIPLIER_TOL:
                return f
            pinned[worst] = 0.0
            continue
        # the longest fraction of the step that keeps every free thrust within its limits
        fraction, blocking = 1.0, -1
        for i in np.flatnonzero(free & (np.abs(step) > STEP_TOL)):
            limit = limits.lower if step[i] < 0.0 else limits.upper[i]
            ratio = max((limit - f[i]) / step[i], 0.0)
            if ratio < fraction:
                fraction, blocking = ratio, i
        f = f + fraction * step
        if blocking >= 0:
            pinned[blocking] = -1.0 if step[blocking] < 0.0 else 1.0
            f[blocking] = limits.lower if step[blocking] < 0.0 else limits.upper[blocking]
    raise RuntimeError(f"minimum-norm allocation of {asked.tolist()!r} did not converge")


def allocate(problem: AllocationProblem, wrench: np.ndarray) -> Allocation:
    """Rotor thrust commands for the wrench ``w = (u_z, τφ, τθ, τψ)`` (N, N m), N.

    The least-norm thrusts within the limits that produce ``w`` (the pseudo-inverse ones when
    they are within the limits), unsaturated; else the least-norm thrusts of the wrench the
    priority settles for (:func:`desaturated_wrench`), saturated; else (nothing attainable)
    the pseudo-inverse thrusts clipped into the limits, saturated.
    """
    wrench = np.asarray(wrench, dtype=float)
    thrusts = pseudo_inverse_thrusts(problem, wrench)
    if thrusts is not None:
        return Allocation(problem.limits.clip(thrusts), saturated=False)
    settled = desaturated_wrench(problem, wrench)
    if settled is None:
        fallback = problem.pseudo_inverse @ wrench
        return Allocation(problem.limits.clip(fallback), saturated=True)
    kept, saturated = settled
    thrusts = minimum_norm_thrusts(problem, kept)
    return Allocation(problem.limits.clip(thrusts), saturated=saturated)


# --------------------------------------------------------------------------------------------
# The rotor stage
# --------------------------------------------------------------------------------------------


def allocator_informed(config: RotorConfig, t: float) -> bool:
    """Whether the allocator allocates for the failed vehicle at time ``t`` s: it has been told
    of the failure (``allocator_informed``) and the failure time has come."""
    failure = config.failure
    return failure is not None and failure.allocator_informed and t >= failure.time


def believed_effectiveness(config: RotorConfig, informed: bool) -> np.ndarray:
    """The 4 x n matrix the allocator allocates with: the healthy ``B``, or, ``informed`` of a
    failure, ``B`` with the failed rotor's column scaled by the remaining fraction."""
    if informed:
        f = config.failure
        return failed_effectiveness_matrix(config.geometry, f.rotor, f.remaining_fraction)
    return effectiveness_matrix(config.geometry)


@lru_cache(maxsize=64)
def allocation_problem(config: RotorConfig, informed: bool) -> AllocationProblem:
    """The allocator of ``config``, for the healthy vehicle or, ``informed``, the failed one."""
    g = config.geometry
    limits = ThrustLimits(float(g.min_thrust), np.array(g.max_thrust_array))
    b = believed_effectiveness(config, informed)
    return AllocationProblem.of(b, limits, PRIORITIES[config.priority])


def has_motor_state(config: RotorConfig) -> bool:
    """Whether the thrusts are closed-loop states lagging their commands (motor dynamics on and
    not the ideal mode)."""
    return config.geometry.has_motor_dynamics and not config.ideal


def motor_thrust_rates(
    config: RotorConfig, commands: np.ndarray, thrusts: np.ndarray
) -> np.ndarray:
    """``ḟ_i = (f_cmd,i - f_i) / τ_m`` clipped to ``±max_thrust_rate``, N/s (first-order lag)."""
    g = config.geometry
    rates = (commands - thrusts) / g.motor_time_constant
    return np.clip(rates, -g.max_thrust_rate, g.max_thrust_rate)


def rotor_health(config: RotorConfig, t: float) -> np.ndarray:
    """Fraction of its thrust each rotor produces at ``t`` s, (n,): ``remaining_fraction`` for
    the failed rotor from the failure time on, 1 otherwise."""
    health = np.ones(config.geometry.n_rotors)
    failure = config.failure
    if failure is not None and t >= failure.time:
        health[failure.rotor] = failure.remaining_fraction
    return health


@lru_cache(maxsize=64)
def real_effectiveness(config: RotorConfig) -> np.ndarray:
    """The real vehicle's 4 x n ``B``: the healthy one (a failure is in the thrusts)."""
    b = effectiveness_matrix(config.geometry)
    b.setflags(write=False)
    return b


def produced_wrench(config: RotorConfig, thrusts: np.ndarray) -> tuple[float, float, float, float]:
    """``(u_z, τφ, τθ, τψ)`` (N, N m) that the actual rotor thrusts (N) produce: the healthy
    ``B`` times them (a failure is in the thrusts, not in the geometry)."""
    uz, roll, pitch, yaw = real_effectiveness(config) @ thrusts
    return float(uz), float(roll), float(pitch), float(yaw)


@dataclass(frozen=True)
class RotorStageOutput:
    """What the rotor stage hands back to the closed loop."""

    applied: tuple[float, float, float, float]
    """Wrench given to the plant: (u_z N, τφ, τθ, τψ N m)."""
    thrust_rates: np.ndarray
    """(n,) d f_i/dt of the thrust states, N/s (zeros when motor dynamics are off)."""
    thrusts: np.ndarray
    """(n,) actual rotor thrusts after the failure, N."""
    saturated: bool
    """Whether the allocator had to give up part of the commanded wrench."""


def stage_from_commands(
    config: RotorConfig,
    t: float,
    commanded: tuple[float, float, float, float],
    allocation: Allocation,
    thrust_states: np.ndarray,
) -> RotorStageOutput:
    """Steps 2-4 of the stage: motor lag, failure and produced wrench for given commands."""
    commands = allocation.thrusts
    if has_motor_state(config):
        thrust_states = np.asarray(thrust_states, dtype=float)
        rates = motor_thrust_rates(config, commands, thrust_states)
        motor_thrusts = thrust_states
    else:
        rates = np.zeros(commands.shape)
        motor_thrusts = commands
    thrusts = rotor_health(config, t) * motor_thrusts
    if config.ideal:
        uz, roll, pitch, yaw = commanded
        applied = (float(uz), float(roll), float(pitch), float(yaw))
        return RotorStageOutput(applied, rates, thrusts, saturated=False)
    return RotorStageOutput(produced_wrench(config, thrusts), rates, thrusts, allocation.saturated)


def rotor_stage(
    config: RotorConfig,
    vehicle: Vehicle,
    t: float,
    commanded: tuple[float, float, float, float],
    thrust_states: np.ndarray,
) -> RotorStageOutput:
    """The rotor stage at time ``t`` s for the commanded wrench (u_z N, τφ, τθ, τψ N m).

    ``thrust_states`` are the n rotor-thrust states of the closed-loop state, N (used only
    with motor dynamics). ``vehicle`` is the nominal vehicle; the rotor geometry carries all
    the stage needs, so it is unused (kept for the closed loop's uniform interface).
    """
    del vehicle
    problem = allocation_problem(config, allocator_informed(config, t))
    allocation = allocate(problem, np.array(commanded, dtype=float))
    return stage_from_commands(config, t, commanded, allocation, thrust_states)
