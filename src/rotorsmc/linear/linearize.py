"""Linearisations of the plant (eq 1-3) and of the closed loop (Section V), for linear design.

:func:`linearize` differentiates the reference model (:mod:`rotorsmc.reference_model`, the one
definition of the equations) by central differences; :func:`hover_linearization` writes the
hover linearisation of eq 2-3 out by hand, so that each checks the other.

Frames and signs are those of docs/conventions.md: inertial z up, body FLU, Z-Y-X Euler
angles with ``R e3 = (cφ sθ cψ + sφ sψ, cφ sθ sψ − sφ cψ, cφ cθ)``. A positive pitch θ tilts
the thrust towards +x (``ẍ = g θ`` at ψ = 0) and a positive roll φ towards −y (``ÿ = −g φ``).
The state is the plant state of the paper, eq 40-46:
``[x, ẋ, y, ẏ, z, ż, φ, φ̇, θ, θ̇, ψ, ψ̇]`` (m, m/s, rad, rad/s).

Two input vectors (``inputs=``):

* ``"virtual"``: ``(ū_z, τφ, τθ, τψ)`` in (m/s², N m, N m, N m), what the controllers output;
  eq 41's feedback linearisation ``u_z = m (g + ū_z)/(cφ cθ)`` on the *nominal* vehicle is
  part of the linearised system (docs/paper-notes.md, A1), the plant is the scenario's true
  one (``Scenario.plant_vehicle``).
* ``"wrench"``: ``(u_z, τφ, τθ, τψ)`` in (N, N m, N m, N m) applied to the plant directly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..controllers import ISMC, PD, Controller, RobustController
from ..conventions import (
    CONTROL_NAMES,
    CONTROLLER_OFFSET,
    F_PHI_REF,
    F_THETA_REF,
    F_UZ_BAR,
    INPUT_NAMES,
    N_CONTROLLER_PER_SUBSYSTEM,
    N_PLANT,
    N_STATE,
    STATE_NAMES,
    SUBSYSTEMS,
    S,
)
from ..disturbance import Disturbances
from ..errors import ConfigError, RotorsmcError
from ..plugins import FullStateController, is_plugin
from ..reference import Hover
from ..reference_model import outer_loop
from ..reference_model.closed_loop import ClosedLoop
from ..reference_model.plant import Attitude, Wrench, accelerations
from ..reference_model.signals import reference_function
from ..scenario import Scenario, controller_from_name
from ..vehicle import Vehicle

INPUT_KINDS = ("virtual", "wrench")
"""The input vectors :func:`linearize` knows (see the module docstring)."""

N_INPUTS = 4

DEFAULT_RELATIVE_STEP = float(np.finfo(float).eps) ** (1.0 / 3.0)
"""ε^(1/3) ≈ 6.06e-6: the step of a central difference that balances its truncation error
h² |f'''|/6 against its rounding error ε |f|/h (both then of order ε^(2/3) ≈ 4e-11 per unit
of |f| and |f'''|)."""

FILTER_STATE_NAMES = {F_THETA_REF: "theta_ref_filter", F_PHI_REF: "phi_ref_filter"}
FILTER_STATE_NAMES[F_UZ_BAR] = "uz_bar_filter"

USED_CONTROLLER_STATES = {PD: 0, ISMC: 1, RobustController: 2}
"""How many of a subsystem law's two closed-loop states each controller integrates
(docs/conventions.md, "Closed-loop state"); the others have zero rate and act on nothing, so
keeping them would add spurious zero eigenvalues."""


def _vector(field_name: str, value: object, size: int) -> tuple[float, ...]:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(field_name, value, f"must be {size} numbers") from None
    if array.shape != (size,):
        shown = array.tolist() if array.size <= 2 * size else f"<array of shape {array.shape}>"
        raise ConfigError(field_name, shown, f"must have {size} entries (shape {array.shape})")
    bad = np.flatnonzero(~np.isfinite(array))
    if bad.size:
        raise ConfigError(f"{field_name}[{int(bad[0])}]", float(array[bad[0]]), "must be finite")
    return tuple(float(v) for v in array)


@dataclass(frozen=True)
class OperatingPoint:
    """A point to linearise about.

    Parameters
    ----------
    state
        Plant state in the paper order (docs/conventions.md), 12 entries, SI units
        (m, m/s, rad, rad/s); ``|φ|, |θ| < π/2`` (eq 41 and W(η) of eq 1 are singular there).
    inputs
        4 entries in the units of the chosen input vector: ``(ū_z m/s², τφ, τθ, τψ N m)`` for
        ``inputs="virtual"``, ``(u_z N, τφ, τθ, τψ N m)`` for ``"wrench"``; ``None`` = the hover
        trim (thrust = weight of the true plant, zero torques).
    """

    state: tuple[float, ...]
    inputs: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        state = _vector("operating_point.state", self.state, N_PLANT)
        for index in (S.PHI, S.THETA):
            if abs(state[index]) >= 0.5 * math.pi:
                raise ConfigError(
                    f"operating_point.state.{STATE_NAMES[index]}",
                    state[index],
                    "must be within (-pi/2, pi/2) rad (eq 41 divides by cos phi cos theta)",
                )
        object.__setattr__(self, "state", state)
        if self.inputs is not None:
            object.__setattr__(
                self, "inputs", _vector("operating_point.inputs", self.inputs, N_INPUTS)
            )

    @classmethod
    def from_value(cls, value: object) -> OperatingPoint:
        """An OperatingPoint itself, or one from a mapping ``{"state": …, "inputs": …}``."""
        if isinstance(value, OperatingPoint):
            return value
        if isinstance(value, Mapping):
            unknown = sorted(set(value) - {"state", "inputs"})
            if unknown:
                key = unknown[0]
                raise ConfigError(f"at.{key}", value[key], "unknown key; valid: state, inputs")
            if "state" not in value:
                raise ConfigError("at", dict(value), "needs a 'state' (12 entries)")
            return cls(value["state"], value.get("inputs"))
        raise ConfigError("at", value, "must be an OperatingPoint or a mapping with 'state'")


@dataclass(frozen=True, eq=False)
class Linearization:
    """``ẋ ≈ f(x0, u0) + A (x − x0) + B (u − u0)``, ``y = C x + D u``.

    Attributes
    ----------
    A, B
        Jacobians of the state rate with respect to the state and the inputs at the operating
        point (read-only arrays), in the units of ``state_names``/``input_names`` per second.
    C, D
        Identity and zero: the output is the full state.
    state_names, input_names
        Names in the order of the rows of A and columns of B: the plant states of
        docs/conventions.md, then (closed loop) the controller states the controller uses
        (``controller_state_<subsystem>_<slot>``) and the outer-loop filters; inputs
        ``uz_bar, tau_phi, tau_theta, tau_psi`` (virtual) or ``uz, tau_phi, …`` (wrench).
    operating_point
        The plant state and inputs linearised about (for the closed loop, the inputs are the
        controller's output there, added to which the closed loop's inputs act).
    system
        ``"plant"`` or ``"closed_loop"``.
    input_kind
        ``"virtual"`` or ``"wrench"``.
    state_at_operating_point, rate_at_operating_point
        x0 (the whole linearised state) and f(x0, u0); the rate is zero at an equilibrium.
    state_indices
        Where each linearised state sits in the closed-loop state of docs/conventions.md
        (``[plant | controller states | filters | rotors]``); 0..11 for the plant.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    operating_point: OperatingPoint
    system: str = "plant"
    input_kind: str = "virtual"
    state_at_operating_point: np.ndarray = field(default=None)
    rate_at_operating_point: np.ndarray = field(default=None)
    state_indices: tuple[int, ...] = tuple(range(N_PLANT))

    def __post_init__(self) -> None:
        n = len(self.state_names)
        object.__setattr__(self, "state_indices", tuple(int(i) for i in self.state_indices))
        for name in ("A", "B", "C", "D", "state_at_operating_point", "rate_at_operating_point"):
            value = getattr(self, name)
            if value is None:
                value = np.zeros(n)
            array = np.array(value, dtype=float)
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A, 1/s, sorted by real part (largest first)."""
        values = np.linalg.eigvals(self.A)
        return values[np.argsort(-values.real, kind="stable")]

    def is_stable(self, margin: float = 0.0) -> bool:
        """Whether every eigenvalue of A has a real part below ``-margin`` (1/s).

        A double eigenvalue on the imaginary axis (a double integrator) may come out of the
        finite differences as ±sqrt(error of A) ≈ ±3e-5 1/s; pass a margin above that to treat
        such a pair as not stable in every case.
        """
        return bool(np.all(self.eigenvalues().real < -margin))

    def to_statespace(self):
        """The system as a ``control.StateSpace`` with named states, inputs and outputs
        (``<state>_out``: C = I).

        Needs python-control (``pip install rotorsmc[control]``), imported here and not by
        ``import rotorsmc``.
        """
        try:
            import control
        except ImportError:
            raise RotorsmcError(
                "to_statespace needs python-control: pip install rotorsmc[control]"
            ) from None
        return control.ss(
            np.array(self.A),
            np.array(self.B),
            np.array(self.C),
            np.array(self.D),
            states=list(self.state_names),
            inputs=list(self.input_names),
            outputs=[f"{n}_out" for n in self.state_names],
            name=f"rotorsmc_{self.system}_{self.input_kind}",
        )


# ----------------------------------------------------------------------- the plant's rate


def _input_kind(inputs: object) -> str:
    if inputs not in INPUT_KINDS:
        raise ConfigError("inputs", inputs, f"must be one of {list(INPUT_KINDS)}")
    return str(inputs)


def _input_names(kind: str) -> tuple[str, ...]:
    return tuple(CONTROL_NAMES) if kind == "virtual" else tuple(INPUT_NAMES)


def plant_rate(
    plant: Vehicle, nominal: Vehicle, state: np.ndarray, inputs: np.ndarray, kind: str
) -> np.ndarray:
    """dx̄/dt of the plant (eq 1-3 per ``plant.model``) without disturbances, SI units.

    ``kind = "virtual"``: ``inputs = (ū_z, τ)`` through eq 41 on ``nominal``;
    ``"wrench"``: ``inputs = (u_z N, τ)`` applied directly.
    """
    p = state
    if kind == "virtual":
        thrust = outer_loop.feedback_linearised_thrust(
            nominal.mass, nominal.gravity, inputs[0], p[S.PHI], p[S.THETA]
        )
    else:
        thrust = inputs[0]
    attitude = Attitude(p[S.PHI], p[S.THETA], p[S.PSI], p[S.P], p[S.Q], p[S.R])
    ddx, ddy, ddz, ddphi, ddtheta, ddpsi = accelerations(
        plant, attitude, Wrench(thrust, inputs[1], inputs[2], inputs[3])
    )
    rate = np.empty(N_PLANT)
    rate[[S.X, S.Y, S.Z, S.PHI, S.THETA, S.PSI]] = p[[S.VX, S.VY, S.VZ, S.P, S.Q, S.R]]
    rate[[S.VX, S.VY, S.VZ, S.P, S.Q, S.R]] = ddx, ddy, ddz, ddphi, ddtheta, ddpsi
    return rate


def central_difference_jacobian(
    function, point: np.ndarray, relative_step: float, scales: np.ndarray | None = None
) -> np.ndarray:
    """∂f/∂v at ``point`` by central differences, one step per variable.

    ``h_j = relative_step · s_j`` with the scale ``s_j = max(|v_j|, 1)`` in the unit of
    variable j (SI: the states, torques and accelerations are of order 1 there, the thrust of
    order m g), or the given ``scales`` (the closed loop's boundary layers,
    :func:`switching_scales`); rounded so that ``v_j ± h_j`` is exact. Column j is
    ``(f(v + h_j e_j) − f(v − h_j e_j)) / (2 h_j)``: truncation error ``h_j² |∂³f/∂v_j³| / 6``,
    rounding error about ``ε |f| / h_j``; with ``relative_step = ε^(1/3)`` both are of order
    ε^(2/3) ≈ 4e-11 relative to ``|∂f/∂v_j| s_j`` when f varies on the scale s_j.
    """
    point = np.asarray(point, dtype=float)
    if scales is None:
        scales = np.maximum(np.abs(point), 1.0)
    columns = []
    for j in range(point.size):
        h = relative_step * scales[j]
        h = (point[j] + h) - point[j]  # a step the floating-point grid represents exactly
        up, down = point.copy(), point.copy()
        up[j] += h
        down[j] -= h
        columns.append((np.asarray(function(up)) - np.asarray(function(down))) / (2.0 * h))
    return np.column_stack(columns)


# ---------------------------------------------------------------------- operating points


def hover_inputs(plant: Vehicle, nominal: Vehicle, kind: str) -> tuple[float, ...]:
    """The trim of a level hover: thrust = the true plant's weight, zero torques.

    Virtual: eq 41 gives ``m_nom (g + ū_z) = m g``, so ``ū_z = g (m / m_nom − 1)`` (0 without
    mass uncertainty); wrench: ``u_z = m g`` (N).
    """
    if kind == "virtual":
        return (plant.gravity * (plant.mass / nominal.mass - 1.0), 0.0, 0.0, 0.0)
    return (plant.hover_thrust, 0.0, 0.0, 0.0)


def hover_state(scenario: Scenario) -> tuple[float, ...]:
    """Level, at rest, at the start of the scenario's reference (position m, yaw rad)."""
    ref = reference_function(scenario.reference)(0.0)
    state = [0.0] * N_PLANT
    state[S.X], state[S.Y], state[S.Z] = ref.position
    state[S.PSI] = ref.yaw
    return tuple(float(v) for v in state)


def _relative_step(step: object) -> float:
    if step is None:
        return DEFAULT_RELATIVE_STEP
    if isinstance(step, bool) or not isinstance(step, (int, float)) or not 0.0 < step < 1.0:
        raise ConfigError("step", step, "must be a relative step in (0, 1), or None")
    return float(step)


# --------------------------------------------------------------------------- linearize


def linearize(
    scenario: Scenario,
    at: OperatingPoint | Mapping | None = None,
    *,
    inputs: str = "virtual",
    controller: Controller | str | None = None,
    step: float | None = None,
) -> Linearization:
    """The plant's, or the closed loop's, linearisation about an operating point.

    Parameters
    ----------
    scenario
        Gives the true plant (``plant_vehicle``: eq 2-3 or eq 1 per ``vehicle.model``, with
        the scenario's uncertainty), the nominal vehicle of eq 41, and for the closed loop the
        architecture (eq 47-48) and the controller.
    at
        An :class:`OperatingPoint` or a mapping ``{"state": (12,), "inputs": (4,)}``. Default:
        hover, level and at rest at the start of the scenario's reference (its position and
        yaw at t = 0), thrust = weight (:func:`hover_inputs`).
    inputs
        ``"virtual"`` (ū_z m/s², τ N m; eq 41 on the nominal vehicle in the loop) or
        ``"wrench"`` (u_z N, τ N m).
    controller
        ``None``: the plant alone. ``"scenario"``, a preset name (``"pd"``, …) or a
        :class:`~rotorsmc.controllers.Controller`: the closed loop of Section V (the
        reference model's ``ClosedLoop.derivative``) with the reference held at the operating
        point's position and yaw (a hover reference), disturbances off and ideal actuators.
        Its A is the Jacobian with respect to the closed-loop state (plant, the controller
        states the law uses, the three outer-loop filters), its eigenvalues the closed-loop
        poles; B is the Jacobian with respect to signals *added* to the controller's outputs
        (virtual) or to the applied wrench after eq 41 (wrench). ``at.inputs`` is not used:
        the controller sets the inputs. ISMC and RC need a differentiable switching function:
        ``switching = "sign"`` is refused. The outer loop's clamps (``max_tilt_deg``,
        ``min_thrust_accel``) are assumed not to bind at the operating point.
    step
        Relative step of the central differences (``h_j = step · max(|v_j|, 1)``); default
        ε^(1/3) ≈ 6.06e-6 (:data:`DEFAULT_RELATIVE_STEP`).

    Returns
    -------
    Linearization
        A (n × n), B (n × 4) in SI units per second, C = I, D = 0, the names, the operating
        point, f(x0, u0).

    Raises
    ------
    ConfigError
        Wrong-sized or non-finite operating point, unknown ``inputs``, a bad step, sign
        switching, rotors on in the closed loop.
    """
    kind = _input_kind(inputs)
    relative_step = _relative_step(step)
    if not isinstance(scenario, Scenario):
        raise ConfigError("scenario", type(scenario).__name__, "must be a rotorsmc Scenario")
    plant, nominal = scenario.plant_vehicle, scenario.vehicle
    point = OperatingPoint(hover_state(scenario)) if at is None else OperatingPoint.from_value(at)
    if controller is not None:
        return _closed_loop_linearization(scenario, point, kind, controller, relative_step)
    trim = point.inputs if point.inputs is not None else hover_inputs(plant, nominal, kind)
    point = OperatingPoint(point.state, trim)
    x0, u0 = np.array(point.state), np.array(trim)

    def rate(v: np.ndarray) -> np.ndarray:
        return plant_rate(plant, nominal, v[:N_PLANT], v[N_PLANT:], kind)

    jacobian = central_difference_jacobian(rate, np.concatenate([x0, u0]), relative_step)
    return Linearization(
        A=jacobian[:, :N_PLANT],
        B=jacobian[:, N_PLANT:],
        C=np.eye(N_PLANT),
        D=np.zeros((N_PLANT, N_INPUTS)),
        state_names=STATE_NAMES,
        input_names=_input_names(kind),
        operating_point=point,
        system="plant",
        input_kind=kind,
        state_at_operating_point=x0,
        rate_at_operating_point=rate(np.concatenate([x0, u0])),
    )


def hover_linearization(vehicle: Vehicle, *, inputs: str = "virtual", yaw: float = 0.0):
    """The hover linearisation of eq 2-3 (and eq 1), written out: level, at rest, at yaw ψ0
    (rad), thrust = m g, zero torques; ``vehicle`` is both the plant and eq 41's nominal model.

    Translation (eq 2, ``m V̇ = R e3 u_z − m g e3`` with ``R e3 ≈ (θ cψ0 + φ sψ0,
    θ sψ0 − φ cψ0, 1)`` to first order): ``ẍ = g (cψ0 θ + sψ0 φ)``, ``ÿ = g (sψ0 θ − cψ0 φ)``,
    so at ψ0 = 0 the textbook ``ẍ = g θ``, ``ÿ = −g φ`` (a positive pitch tilts the thrust to
    +x, a positive roll to −y: z up, FLU body, docs/conventions.md). ``z̈ = ū_z`` (virtual: eq
    41 cancels the tilt exactly and ∂(1/(cφ cθ)) vanishes at level) or ``z̈ = δu_z / m``
    (wrench, N).

    Rotation: the gyroscopic terms a2-a4 of eq 3 and ``ψ̇² Ixz`` are quadratic in the rates
    and vanish to first order, leaving ``η̈ = I⁻¹ τ``: for eq 2, ``φ̈ = (Izz τφ − Ixz τψ)/a1``,
    ``θ̈ = τθ/Iyy``, ``ψ̈ = (Ixx τψ − Ixz τφ)/a1`` with ``a1 = Ixx Izz − Ixz²`` (eq 3); for eq 1
    at ω = 0 and W(0) = I the inverse of the full tensor (Ixy, Iyz included).
    """
    kind = _input_kind(inputs)
    g = vehicle.gravity
    c, s = math.cos(yaw), math.sin(yaw)
    a = np.zeros((N_PLANT, N_PLANT))
    for position, rate in ((S.X, S.VX), (S.Y, S.VY), (S.Z, S.VZ)):
        a[position, rate] = 1.0
    for angle, rate in ((S.PHI, S.P), (S.THETA, S.Q), (S.PSI, S.R)):
        a[angle, rate] = 1.0
    a[S.VX, S.THETA], a[S.VX, S.PHI] = g * c, g * s
    a[S.VY, S.THETA], a[S.VY, S.PHI] = g * s, -g * c
    b = np.zeros((N_PLANT, N_INPUTS))
    b[S.VZ, 0] = 1.0 if kind == "virtual" else 1.0 / vehicle.mass
    if vehicle.model == "paper":
        a1 = vehicle.Ixx * vehicle.Izz - vehicle.Ixz * vehicle.Ixz
        inverse_inertia = np.array(
            [
                [vehicle.Izz / a1, 0.0, -vehicle.Ixz / a1],
                [0.0, 1.0 / vehicle.Iyy, 0.0],
                [-vehicle.Ixz / a1, 0.0, vehicle.Ixx / a1],
            ]
        )
    else:
        inverse_inertia = np.linalg.inv(vehicle.inertia_matrix)
    b[[S.P, S.Q, S.R], 1:] = inverse_inertia
    state = [0.0] * N_PLANT
    state[S.PSI] = float(yaw)
    trim = hover_inputs(vehicle, vehicle, kind)
    return Linearization(
        A=a,
        B=b,
        C=np.eye(N_PLANT),
        D=np.zeros((N_PLANT, N_INPUTS)),
        state_names=STATE_NAMES,
        input_names=_input_names(kind),
        operating_point=OperatingPoint(tuple(state), trim),
        system="plant",
        input_kind=kind,
        state_at_operating_point=np.array(state),
        rate_at_operating_point=np.zeros(N_PLANT),
    )


# ------------------------------------------------------------------------- closed loop


class _OffsetClosedLoop(ClosedLoop):
    """The reference model's closed loop with a signal added to the controller's outputs
    (virtual) or to the applied wrench (wrench): the closed loop's input for B."""

    input_kind: str = "virtual"
    input_offset: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def applied_wrench(self, p, actions, dist):
        offset = self.input_offset
        if self.input_kind == "virtual":
            actions = tuple(a + d for a, d in zip(actions, offset, strict=True))
            return super().applied_wrench(p, actions, dist)
        wrench = super().applied_wrench(p, actions, dist)
        return Wrench(*(w + d for w, d in zip(wrench, offset, strict=True)))


def _resolve_controller(scenario: Scenario, controller: Controller | str) -> Controller:
    if controller == "scenario":
        resolved = scenario.controller
    elif isinstance(controller, str):
        resolved = controller_from_name(controller, scenario)
    elif isinstance(controller, Controller):
        resolved = controller
    else:
        raise ConfigError(
            "controller", controller, "must be None, 'scenario', a preset name or a Controller"
        )
    if getattr(resolved, "switching", None) == "sign":
        raise ConfigError(
            "controller.switching",
            "sign",
            "is not differentiable; linearize a copy with switching = 'saturation' or 'tanh'",
        )
    if type(resolved) not in USED_CONTROLLER_STATES and not is_plugin(resolved):
        raise ConfigError(
            "controller",
            type(resolved).__name__,
            "linearize knows PD, ISMC, RobustController and plug-in controllers",
        )
    return resolved


def _closed_loop_indices(controller: Controller) -> tuple[list[int], list[str]]:
    indices, names = list(range(N_PLANT)), list(STATE_NAMES)
    if is_plugin(controller):
        # a plug-in's own states follow the built-in layout; a full-state law leaves the
        # outer-loop filters out of the loop (they would be spurious zero eigenvalues)
        indices += list(range(N_STATE, N_STATE + controller.state_count()))
        names += list(controller.state_names())
        if isinstance(controller, FullStateController):
            return indices, names
        for index in sorted(FILTER_STATE_NAMES):
            indices.append(index)
            names.append(FILTER_STATE_NAMES[index])
        return indices, names
    used = USED_CONTROLLER_STATES[type(controller)]
    for i, subsystem in enumerate(SUBSYSTEMS):
        for slot in range(used):
            indices.append(CONTROLLER_OFFSET + N_CONTROLLER_PER_SUBSYSTEM * i + slot)
            names.append(f"controller_state_{subsystem}_{slot}")
    for index in sorted(FILTER_STATE_NAMES):
        indices.append(index)
        names.append(FILTER_STATE_NAMES[index])
    return indices, names


def switching_scales(
    surface_jacobian: np.ndarray, boundary_layer: float, scales: np.ndarray
) -> np.ndarray:
    """The scale on which a boundary-layer law's rates vary along each variable.

    ``sat(σ/ε)`` and ``tanh(σ/ε)`` (docs/paper-notes.md, C12) bend within |σ| ≈ ε, which along
    variable j is a width of ``ε / max_i |∂σ_i/∂v_j|`` (σ_i the sliding variables: ISMC's σ,
    RC's Φ); the scale of variable j is the smaller of that and ``scales[j]``. The paper RC's
    Φ moves by about 300 per unit of the φ_ref filter state (measured), so with ε = 0.01 the
    step along it is 3e-5 of the SI one; with the SI step the poles are wrong (measured, paper
    RC with tanh: A off by 1e-2 relative at the default step, an unstable pole at a relative
    step of 1e-4).
    """
    sensitivity = np.abs(surface_jacobian).max(axis=0)
    with np.errstate(divide="ignore"):
        width = np.where(sensitivity > 0.0, boundary_layer / sensitivity, np.inf)
    return np.minimum(scales, width)


def _closed_loop_linearization(
    scenario: Scenario, point: OperatingPoint, kind: str, controller, relative_step: float
) -> Linearization:
    resolved = _resolve_controller(scenario, controller)
    if scenario.rotors is not None:
        raise ConfigError(
            "rotors",
            "on",
            "the allocator is not differentiable; linearize a copy with rotors = None",
        )
    state = point.state
    hold = Hover(position=(state[S.X], state[S.Y], state[S.Z]), yaw=state[S.PSI])
    held = scenario.replace(
        controller=resolved, reference=hold, disturbances=Disturbances(), initial_state=state
    )
    loop = _OffsetClosedLoop(held)
    loop.input_kind = kind
    full = np.zeros(N_STATE + (resolved.state_count() if is_plugin(resolved) else 0))
    full[:N_PLANT] = state
    full = loop.start_up(full)  # records each law's e(0), starts the filters on their inputs
    indices, names = _closed_loop_indices(resolved)
    n = len(indices)

    def rate(v: np.ndarray) -> np.ndarray:
        x = full.copy()
        x[indices] = v[:n]
        loop.input_offset = tuple(float(d) for d in v[n:])
        return loop.derivative(0.0, x)[0][indices]

    def surfaces(v: np.ndarray) -> np.ndarray:
        x = full.copy()
        x[indices] = v[:n]
        loop.input_offset = tuple(float(d) for d in v[n:])
        sample = loop.derivative(0.0, x)[1]
        return np.array([sample.laws[name].surface for name in SUBSYSTEMS])

    v0 = np.concatenate([full[indices], np.zeros(N_INPUTS)])
    scales = np.maximum(np.abs(v0), 1.0)
    if not isinstance(resolved, PD) and not is_plugin(resolved):
        surface_jacobian = central_difference_jacobian(surfaces, v0, relative_step)
        scales = switching_scales(surface_jacobian, resolved.boundary_layer, scales)
    jacobian = central_difference_jacobian(rate, v0, relative_step, scales)
    loop.input_offset = (0.0,) * N_INPUTS
    rate0, sample = loop.derivative(0.0, full)
    trim = sample.actions if kind == "virtual" else tuple(sample.applied)
    return Linearization(
        A=jacobian[:, :n],
        B=jacobian[:, n:],
        C=np.eye(n),
        D=np.zeros((n, N_INPUTS)),
        state_names=tuple(names),
        input_names=_input_names(kind),
        operating_point=OperatingPoint(state, tuple(float(u) for u in trim)),
        system="closed_loop",
        input_kind=kind,
        state_at_operating_point=full[indices],
        rate_at_operating_point=rate0[indices],
        state_indices=tuple(indices),
    )


__all__ = [
    "DEFAULT_RELATIVE_STEP",
    "INPUT_KINDS",
    "Linearization",
    "OperatingPoint",
    "central_difference_jacobian",
    "hover_inputs",
    "hover_linearization",
    "linearize",
    "plant_rate",
    "switching_scales",
]
