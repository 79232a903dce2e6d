"""Linear time-invariant controllers of any order, compiled, with their matrices as data.

Two forms, both continuous time (``ẋ_c = A x_c + B e``, ``u = C x_c + D e``):

- :class:`SubsystemLTI`: one SISO/SIMO controller per subsystem (z, φ, θ, ψ) inside the paper's
  loops, on the subsystem's error ``e = (e, ė)`` (measured - reference), like PD, ISMC and RC;
  the output is ū_z (m/s²) for z and a torque (N m) for the angles. A PID with a filtered
  derivative is one (:meth:`SubsystemLTI.pid`).
- :class:`StateSpaceController`: one MIMO controller for the vehicle on the full error
  ``e = x̄ - x̄_ref`` (12, the plant state order of docs/conventions.md; the reference of φ, θ
  and their rates is 0, of ψ the yaw reference), output (ū_z, τφ, τθ, τψ); an LQR gain is
  one of order 0 (:meth:`StateSpaceController.from_gain`).

Both are plug-ins (:mod:`rotorsmc.plugins`) whose compiled law reads A, B, C, D from the
parameter array: new gains or a new order never recompile (one generated kernel per form).
Constructors take numpy arrays or python-control ``StateSpace``/``TransferFunction`` objects
(python-control is the optional extra ``rotorsmc[control]``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .conventions import N_PLANT, SUBSYSTEMS
from .errors import ConfigError
from .plugins import FullStateController, SubsystemController

N_ERROR = 2  # a subsystem's error (e, ė)
N_ACTIONS = 4


def _matrix(name: str, value, shape: tuple[int, int]) -> tuple[tuple[float, ...], ...]:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(name, value, "must be a matrix of numbers") from None
    if arr.size == 0 and 0 in shape:
        arr = arr.reshape(shape)
    if arr.ndim == 1 and shape[0] == 1:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or arr.shape != shape:
        raise ConfigError(name, list(np.shape(arr)), f"must be {shape[0]} x {shape[1]}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(name, arr.tolist(), "must be finite")
    return tuple(tuple(float(v) for v in row) for row in arr)


def _state_space(system, field_name: str):
    """(A, B, C, D) of a python-control system or of a 4-tuple of arrays."""
    return _state_space_dt(system, field_name)[:4]


def _state_space_dt(system, field_name: str):
    """(A, B, C, D, dt) of a python-control system (dt None: continuous) or a 4-tuple."""
    if isinstance(system, (tuple, list)) and len(system) == 4:
        return (*(np.atleast_2d(np.array(m, dtype=float)) for m in system), None)
    try:
        import control
    except ImportError:
        raise ConfigError(
            field_name, type(system).__name__, "needs python-control: pip install rotorsmc[control]"
        ) from None
    if isinstance(system, control.TransferFunction):
        system = control.tf2ss(system)
    if not isinstance(system, control.StateSpace):
        raise ConfigError(
            field_name, type(system).__name__, "must be (A, B, C, D) or a python-control system"
        )
    dt = None
    if not system.isctime():
        if system.dt is True or not system.dt or system.dt <= 0:
            raise ConfigError(field_name, f"dt = {system.dt}", "a discrete system needs dt > 0 s")
        dt = float(system.dt)
    matrices = (system.A, system.B, system.C, system.D)
    return (*(np.atleast_2d(np.array(m, dtype=float)) for m in matrices), dt)


# ---------------------------------------------------------------------------- per subsystem


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def subsystem_lti_law(t, error, state, params, subsystem, state_rate, diagnostics):
    """``ẋ_c = A x_c + B e``, ``u = C x_c + D e``; params = (A row-major n x n, B n x 2,
    C 1 x n, D 1 x 2) with n = state.size."""
    n = state.size
    b0 = n * n
    c0 = b0 + N_ERROR * n
    d0 = c0 + n
    e1, e2 = error[0], error[1]
    u = params[d0] * e1 + params[d0 + 1] * e2
    for i in range(n):
        acc = params[b0 + N_ERROR * i] * e1 + params[b0 + N_ERROR * i + 1] * e2
        for k in range(n):
            acc += params[n * i + k] * state[k]
        state_rate[i] = acc
        u += params[c0 + i] * state[i]
    return u


@dataclass(frozen=True)
class SubsystemLTI(SubsystemController):
    """One LTI controller per subsystem on (e, ė): ``systems[s] = (A, B, C, D)`` with A n x n,
    B n x 2, C 1 x n, D 1 x 2 (units: the subsystem's control per unit of error). Orders may
    differ: lower ones are padded with decoupled zero states to the largest."""

    systems: dict = field(default_factory=dict)
    law = subsystem_lti_law

    def __post_init__(self) -> None:
        if not isinstance(self.systems, dict) or set(self.systems) != set(SUBSYSTEMS):
            raise ConfigError(
                "controller.systems", self.systems, f"must define each of {list(SUBSYSTEMS)}"
            )
        order = 0
        checked = {}
        for s in SUBSYSTEMS:
            sys_s = self.systems[s]
            if not isinstance(sys_s, (tuple, list)) or len(sys_s) != 4:
                raise ConfigError(f"controller.systems.{s}", sys_s, "must be (A, B, C, D)")
            a = np.atleast_2d(np.array(sys_s[0], dtype=float)) if np.size(sys_s[0]) else None
            n = 0 if a is None else a.shape[0]
            checked[s] = (
                _matrix(f"controller.systems.{s}.A", sys_s[0] if n else np.zeros((0, 0)), (n, n)),
                _matrix(f"controller.systems.{s}.B", sys_s[1] if n else np.zeros((0, 2)), (n, 2)),
                _matrix(f"controller.systems.{s}.C", sys_s[2] if n else np.zeros((1, 0)), (1, n)),
                _matrix(f"controller.systems.{s}.D", sys_s[3], (1, N_ERROR)),
            )
            order = max(order, n)
        object.__setattr__(self, "systems", checked)
        object.__setattr__(self, "order", order)

    @property
    def n_states(self) -> int:  # type: ignore[override]
        return self.order

    def __hash__(self) -> int:
        return hash(tuple(sorted(self.systems.items())))

    def parameter_rows(self, nominal) -> np.ndarray:
        n = self.order
        rows = []
        for s in SUBSYSTEMS:
            a, b, c, d = (np.array(m, dtype=float) for m in self.systems[s])
            k = a.shape[0]
            A = np.zeros((n, n))
            B = np.zeros((n, N_ERROR))
            C = np.zeros((1, n))
            A[:k, :k], B[:k], C[:, :k] = a.reshape(k, k), b.reshape(k, N_ERROR), c.reshape(1, k)
            rows.append(np.concatenate([A.ravel(), B.ravel(), C.ravel(), d.ravel()]))
        return np.array(rows)

    @classmethod
    def from_systems(cls, systems: dict, *, feedback: str = "negative") -> SubsystemLTI:
        """From ``{subsystem: system}``: (A, B, C, D) arrays or python-control StateSpace /
        TransferFunction objects with input e (1 input) or (e, ė) (2 inputs) and one output.
        ``feedback="negative"`` (python-control's convention): u = -system(e); ``"positive"``:
        u = system(e)."""
        if feedback not in ("negative", "positive"):
            raise ConfigError("feedback", feedback, "must be 'negative' or 'positive'")
        sign = -1.0 if feedback == "negative" else 1.0
        if not isinstance(systems, dict):
            raise ConfigError("controller.systems", systems, "must be a table by subsystem")
        out = {}
        periods = set()
        for s, system in systems.items():
            a, b, c, d, dt = _state_space_dt(system, f"controller.systems.{s}")
            periods.add(dt)
            n_in = b.shape[1] if b.size else d.shape[1]
            if n_in not in (1, 2) or d.shape[0] != 1 or d.shape[1] != n_in:
                raise ConfigError(
                    f"controller.systems.{s}",
                    f"{d.shape[0]} outputs x {d.shape[1]} inputs",
                    "must have 1 output and 1 input (e) or 2 inputs (e, ė)",
                )
            if n_in == 1:
                b = np.hstack([b.reshape(-1, 1), np.zeros((b.shape[0], 1))])
                d = np.hstack([d, np.zeros((1, 1))])
            out[s] = (a, b, sign * c, sign * d)
        if len(periods) > 1:
            raise ConfigError(
                "controller.systems", sorted(map(str, periods)), "must share one sample period"
            )
        (dt,) = periods
        if dt is not None:
            return DiscreteSubsystemLTI(systems=out, sample_period=dt)
        return cls(systems=out)

    @classmethod
    def pid(cls, gains: dict, derivative_filter: float = 0.01) -> SubsystemLTI:
        """PID with a filtered derivative per subsystem, ``u = -(k_p e + k_i ∫e + k_d ė_f)``
        with ``ė_f`` = ė through ``1/(τ s + 1)`` (τ = ``derivative_filter``, s):
        ``gains[s] = (k_p, k_i, k_d)``. States: ∫e and the filtered ė."""
        tau = float(derivative_filter)
        if not tau > 0:
            raise ConfigError("derivative_filter", derivative_filter, "must be > 0")
        systems = {}
        for s in SUBSYSTEMS:
            kp, ki, kd = (float(v) for v in gains[s])
            A = [[0.0, 0.0], [0.0, -1.0 / tau]]
            B = [[1.0, 0.0], [0.0, 1.0 / tau]]
            C = [[-ki, -kd]]
            D = [[-kp, 0.0]]
            systems[s] = (A, B, C, D)
        return cls(systems=systems)


# ------------------------------------------------------------------------------- full state


@njit(cache=True, inline="always")
def _reference_state(reference, j):
    """Entry j of x̄_ref in the plant state order, from the reference vector (plugins.
    REFERENCE_FIELDS): positions and velocities, zero roll and pitch, yaw and its rate."""
    if j == 0:
        return reference[0]
    if j == 1:
        return reference[1]
    if j == 2:
        return reference[3]
    if j == 3:
        return reference[4]
    if j == 4:
        return reference[6]
    if j == 5:
        return reference[7]
    if j == 10:
        return reference[9]
    if j == 11:
        return reference[10]
    return 0.0


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def state_space_law(t, plant_state, reference, params, state, state_rate, diagnostics, action):
    """``ẋ_c = A x_c + B e``, ``(ū_z, τφ, τθ, τψ) = C x_c + D e`` with e = x̄ - x̄_ref; params =
    (A n x n, B n x 12, C 4 x n, D 4 x 12) row-major, n = state.size."""
    n = state.size
    b0 = n * n
    c0 = b0 + N_PLANT * n
    d0 = c0 + N_ACTIONS * n
    for i in range(N_ACTIONS):
        action[i] = 0.0
    for i in range(n):
        state_rate[i] = 0.0
        for k in range(n):
            state_rate[i] += params[n * i + k] * state[k]
    for j in range(N_PLANT):
        e = plant_state[j] - _reference_state(reference, j)
        for i in range(n):
            state_rate[i] += params[b0 + N_PLANT * i + j] * e
        for i in range(N_ACTIONS):
            action[i] += params[d0 + N_PLANT * i + j] * e
    for i in range(N_ACTIONS):
        for k in range(n):
            action[i] += params[c0 + n * i + k] * state[k]


@dataclass(frozen=True)
class StateSpaceController(FullStateController):
    """A MIMO LTI controller on the full error e = x̄ - x̄_ref (12) with output (ū_z m/s²,
    τφ, τθ, τψ N m): A n x n, B n x 12, C 4 x n, D 4 x 12 (order n >= 0)."""

    A: tuple = ()
    B: tuple = ()
    C: tuple = ()
    D: tuple = ()
    law = state_space_law

    def __post_init__(self) -> None:
        n = int(np.shape(self.A)[0]) if np.size(self.A) else 0
        object.__setattr__(self, "A", _matrix("controller.A", self.A if n else np.zeros((0, 0)),
                                              (n, n)))  # fmt: skip
        object.__setattr__(
            self, "B", _matrix("controller.B", self.B if n else np.zeros((0, N_PLANT)),
                               (n, N_PLANT))
        )  # fmt: skip
        object.__setattr__(
            self, "C", _matrix("controller.C", self.C if n else np.zeros((N_ACTIONS, 0)),
                               (N_ACTIONS, n))
        )  # fmt: skip
        object.__setattr__(self, "D", _matrix("controller.D", self.D, (N_ACTIONS, N_PLANT)))

    @property
    def n_states(self) -> int:  # type: ignore[override]
        return len(self.A)

    def parameter_vector(self, nominal) -> np.ndarray:
        parts = [np.array(m, dtype=float).ravel() for m in (self.A, self.B, self.C, self.D)]
        return np.concatenate(parts)

    @classmethod
    def from_gain(cls, K) -> StateSpaceController:
        """The static state feedback ``u = -K e`` (K 4 x 12, e.g. ``control.lqr(A, B, Q, R)[0]``
        on :func:`rotorsmc.linearize`'s hover model with ``inputs="virtual"``)."""
        K = np.atleast_2d(np.array(K, dtype=float))
        if K.shape != (N_ACTIONS, N_PLANT):
            raise ConfigError("controller.K", list(K.shape), f"must be {N_ACTIONS} x {N_PLANT}")
        return cls(D=(-K).tolist())

    @classmethod
    def from_system(cls, system, *, feedback: str = "negative") -> StateSpaceController:
        """From a python-control StateSpace/TransferFunction or (A, B, C, D) with 12 inputs (e)
        and 4 outputs; ``feedback="negative"``: u = -system(e)."""
        if feedback not in ("negative", "positive"):
            raise ConfigError("feedback", feedback, "must be 'negative' or 'positive'")
        a, b, c, d, dt = _state_space_dt(system, "controller")
        if d.shape != (N_ACTIONS, N_PLANT):
            raise ConfigError(
                "controller",
                f"{d.shape[0]} outputs x {d.shape[1]} inputs",
                f"must have {N_ACTIONS} outputs (ū_z, τφ, τθ, τψ) and {N_PLANT} inputs (the "
                "error of the plant state)",
            )
        sign = -1.0 if feedback == "negative" else 1.0
        n = a.shape[0] if a.size else 0
        if dt is not None:
            cls, extra = DiscreteStateSpaceController, {"sample_period": dt}
        else:
            extra = {}
        return cls(
            **extra,
            A=a.reshape(n, n).tolist(),
            B=b.reshape(n, N_PLANT).tolist(),
            C=(sign * c.reshape(N_ACTIONS, n)).tolist(),
            D=(sign * d).tolist(),
        )


# ----------------------------------------------------------------------------- discrete time


def _check_period(value) -> float:
    try:
        ts = float(value)
    except (TypeError, ValueError):
        raise ConfigError(
            "controller.sample_period", value, "must be a number of seconds"
        ) from None
    if not ts > 0 or not np.isfinite(ts):
        raise ConfigError("controller.sample_period", value, "must be > 0 s")
    return ts


@njit(cache=True, error_model="numpy")
def held_output_law(t, error, state, params, subsystem, state_rate, diagnostics):
    """Between samples the discrete controller's states hold; the output is the held one
    (state (x (n), held u, scratch (n)))."""
    for i in range(state.size):
        state_rate[i] = 0.0
    return state[(state.size - 1) // 2]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def discrete_subsystem_update(t, error, state, params, subsystem):
    """At a sample: ``u_k = C x_k + D e_k`` (held until the next), ``x_{k+1} = A x_k + B e_k``;
    state = (x (n), held u, x_{k+1} as computed (n): the update's scratch, since the kernel's
    code allocates nothing), params as :func:`subsystem_lti_law`'s."""
    n = (state.size - 1) // 2
    b0 = n * n
    c0 = b0 + N_ERROR * n
    d0 = c0 + n
    e1, e2 = error[0], error[1]
    u = params[d0] * e1 + params[d0 + 1] * e2
    for i in range(n):
        acc = params[b0 + N_ERROR * i] * e1 + params[b0 + N_ERROR * i + 1] * e2
        for k in range(n):
            acc += params[n * i + k] * state[k]
        state[n + 1 + i] = acc
        u += params[c0 + i] * state[i]
    for i in range(n):
        state[i] = state[n + 1 + i]
    state[n] = u


@dataclass(frozen=True)
class DiscreteSubsystemLTI(SubsystemLTI):
    """A discrete-time :class:`SubsystemLTI`: ``x_{k+1} = A x_k + B e_k``,
    ``u_k = C x_k + D e_k`` sampled every ``sample_period`` s (a whole number of integration
    steps) with a zero-order hold between samples. Its states are x, the held u and the
    update's scratch copy of x (n + 1 + n)."""

    sample_period: float = 0.01
    law = held_output_law
    update = discrete_subsystem_update

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "sample_period", _check_period(self.sample_period))

    @property
    def n_states(self) -> int:  # type: ignore[override]
        return 2 * self.order + 1

    def __hash__(self) -> int:
        return hash((tuple(sorted(self.systems.items())), self.sample_period))


@njit(cache=True, error_model="numpy")
def held_actions_law(t, plant_state, reference, params, state, state_rate, diagnostics, action):
    """Between samples the states hold; the actions are the held ones (state (x (n), held
    actions (4), scratch (n)))."""
    n = (state.size - N_ACTIONS) // 2
    for i in range(state.size):
        state_rate[i] = 0.0
    for i in range(N_ACTIONS):
        action[i] = state[n + i]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def discrete_state_space_update(t, plant_state, reference, params, state):
    """At a sample: ``u_k = C x_k + D e_k`` (held), ``x_{k+1} = A x_k + B e_k``, e = x̄ - x̄_ref;
    state = (x (n), held actions (4), scratch (n)), params as :func:`state_space_law`'s."""
    n = (state.size - N_ACTIONS) // 2
    b0 = n * n
    c0 = b0 + N_PLANT * n
    d0 = c0 + N_ACTIONS * n
    new = n + N_ACTIONS  # where x_{k+1} is built (the kernel's code allocates nothing)
    for i in range(N_ACTIONS):
        acc = 0.0
        for k in range(n):
            acc += params[c0 + n * i + k] * state[k]
        state[n + i] = acc
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += params[n * i + k] * state[k]
        state[new + i] = acc
    for j in range(N_PLANT):
        e = plant_state[j] - _reference_state(reference, j)
        for i in range(n):
            state[new + i] += params[b0 + N_PLANT * i + j] * e
        for i in range(N_ACTIONS):
            state[n + i] += params[d0 + N_PLANT * i + j] * e
    for i in range(n):
        state[i] = state[new + i]


@dataclass(frozen=True)
class DiscreteStateSpaceController(StateSpaceController):
    """A discrete-time :class:`StateSpaceController` sampled every ``sample_period`` s with a
    zero-order hold; its states are x, the 4 held actions and the update's scratch (n)."""

    sample_period: float = 0.01
    law = held_actions_law
    update = discrete_state_space_update

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "sample_period", _check_period(self.sample_period))

    @property
    def n_states(self) -> int:  # type: ignore[override]
        return 2 * len(self.A) + N_ACTIONS
