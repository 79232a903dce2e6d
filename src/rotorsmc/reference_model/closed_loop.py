"""The whole closed loop of Section V, one readable right-hand side.

At time t and closed-loop state x (layout of docs/conventions.md: plant, two states per
subsystem controller, the outer-loop filters, rotor thrusts):

1. the reference and the disturbances at t (:mod:`.signals`);
2. altitude first: ū_z from the z law on ``e_z`` (ū_z feeds eq 47-48);
3. the virtual attitude references θ_ref (eq 47) and φ_ref (eq 48), their rates from a dirty
   derivative (docs/paper-notes.md, eq 47-48), and the angle laws on ``e_φ``, ``e_θ``, ``e_ψ``;
4. the control-signal disturbances, then eq 41's thrust on the nominal vehicle;
5. the rotor stage when rotors are on (:mod:`.rotors`);
6. the plant (eq 2-3 or eq 1, :mod:`.plant`) plus the acceleration disturbances ξ (eq 49).

:meth:`ClosedLoop.start_up` is what happens once at t = 0: each law's initial error is
recorded (ISMC's ``e(0)`` of eq 55) and the filter states start at the values they filter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..controllers import Controller
from ..conventions import (
    CONTROLLER_OFFSET,
    F_PHI_REF,
    F_THETA_REF,
    F_UZ_BAR,
    N_PLANT,
    N_STATE,
    ROTOR_OFFSET,
    SUBSYSTEMS,
)
from ..errors import ConfigError
from ..plugins import FullStateController, SubsystemController
from ..scenario import Scenario
from ..vehicle import PLANT_MODELS
from . import outer_loop as eq
from .laws import LawOutput, PluginFullStateLaw, PluginSubsystemLaw, subsystem_laws
from .plant import Attitude, Wrench, accelerations
from .rotors import rotor_stage
from .sensing import SensorChain
from .signals import (
    DisturbanceSample,
    ReferenceSample,
    disturbance_terms,
    disturbance_values,
    reference_function,
)


class PlantState(NamedTuple):
    """The plant state x̄ in the paper order (eq 40-46), SI units."""

    x: float
    vx: float
    y: float
    vy: float
    z: float
    vz: float
    phi: float
    phi_rate: float
    theta: float
    theta_rate: float
    psi: float
    psi_rate: float


class Sample(NamedTuple):
    """Everything the closed loop computes at one instant besides dx/dt (SI units)."""

    reference: ReferenceSample
    phi_ref: float  # rad (eq 48)
    theta_ref: float  # rad (eq 47)
    phi_ref_rate: float  # rad/s, as the angle error uses it
    theta_ref_rate: float
    actions: tuple[float, float, float, float]  # ū_z m/s², τφ, τθ, τψ N m from the laws
    applied: Wrench  # what the plant receives (after disturbances, eq 41 and the rotors)
    disturbances: DisturbanceSample
    laws: dict  # subsystem -> LawOutput
    saturated: bool
    rotor_thrusts: tuple[float, ...]  # N (empty when rotors are off)
    plugin_diagnostics: tuple[float, ...] = ()  # a plug-in controller's, in its order
    sensed: tuple[float, ...] = ()  # measured then estimated plant states (sensing on)


def reference_vector(ref: ReferenceSample) -> list[float]:
    """The reference in the order a full-state plug-in reads it (plugins.REFERENCE_FIELDS)."""
    return [
        ref.position[0], ref.velocity[0], ref.acceleration[0],
        ref.position[1], ref.velocity[1], ref.acceleration[1],
        ref.position[2], ref.velocity[2], ref.acceleration[2],
        ref.yaw, ref.yaw_rate, ref.yaw_acceleration,
    ]  # fmt: skip


def controller_states(x: list, index: int) -> tuple[float, float]:
    """The two states of subsystem ``index``'s law."""
    return x[CONTROLLER_OFFSET + 2 * index], x[CONTROLLER_OFFSET + 2 * index + 1]


@dataclass
class ClosedLoop:
    """The closed loop of one scenario (one disturbance draw)."""

    scenario: Scenario
    seed: int | np.random.SeedSequence | None = None

    def __post_init__(self) -> None:
        sc = self.scenario
        if sc.vehicle.model not in PLANT_MODELS:
            raise ConfigError("vehicle.model", sc.vehicle.model, "is not a known plant model")
        self.plant = sc.plant_vehicle
        self.nominal = sc.vehicle
        self.loop = sc.architecture
        controller = sc.controller
        self.full_state = None
        self.n_plugin_states = 0
        if isinstance(controller, SubsystemController):
            self.laws = {
                s: PluginSubsystemLaw(controller, sc.vehicle, i) for i, s in enumerate(SUBSYSTEMS)
            }
            self.n_plugin_states = controller.state_count()
        elif isinstance(controller, FullStateController):
            self.laws = {}
            self.full_state = PluginFullStateLaw(controller, sc.vehicle)
            self.n_plugin_states = controller.state_count()
        else:
            self.laws = subsystem_laws(controller, sc.vehicle)
        self.reference = reference_function(sc.reference)
        self.terms = disturbance_terms(
            sc.disturbances, sc.duration, sc.step, self.seed, plant=self.plant
        )
        self.rotors = sc.rotors
        self.n_rotors = 0 if sc.rotors is None else sc.rotors.geometry.n_rotors
        self.initial_errors: dict[str, tuple[float, float]] | None = None
        self._sampling = False  # True during a sampled plug-in's update pass (sample)
        self.sample_steps = (
            controller.sample_steps(sc.step)
            if isinstance(controller, (SubsystemController, FullStateController))
            else 0
        )
        # A built-in law run as a digital controller (Controller.sample_period): between its
        # samples the runner sets ``holding`` and the right-hand side reuses what the last
        # sample computed (actions, controller and filter state rates, references, outputs).
        self.hold_steps = (
            controller.hold_steps(sc.step) if isinstance(controller, Controller) else 0
        )
        self.holding = False
        self.held: tuple | None = None
        self.sensors = None if sc.sensing.ideal else SensorChain(sc.sensing, sc.step, sc.duration)
        self.estimate: PlantState | None = None  # what the controllers read (sensing on)
        self.sensed: tuple[float, ...] = ()

    # ------------------------------------------------------------------------------ sensing

    def sense(self, k: int, state, applied=(0.0, 0.0, 0.0, 0.0)) -> None:
        """Read the sensors at step k's sample (true plant state ``state[:12]``): the
        estimate the controllers read during the step's stages (nothing with ideal sensing);
        ``applied``: the previous sample's wrench (a user's estimator reads it)."""
        if self.sensors is not None:
            t = k * self.scenario.step
            measured, estimated = self.sensors.read(k, state[:N_PLANT], applied, t)
            self.estimate = PlantState._make(estimated)
            self.sensed = measured + estimated

    def seen(self, p: PlantState) -> PlantState:
        """The plant state as the controllers see it: the estimate, or the truth ``p``."""
        return p if self.estimate is None else self.estimate

    # ------------------------------------------------------------------ the pieces in order

    def altitude_error(self, p: PlantState, ref: ReferenceSample) -> tuple[float, float]:
        return p.z - ref.position[2], p.vz - ref.velocity[2]

    def virtual_references(self, p: PlantState, ref: ReferenceSample, uz_virtual: float):
        """(φ_ref, θ_ref) of eq 48 and 47 from the x/y errors and the ū_z they divide by."""
        gu = eq.thrust_acceleration(self.loop, self.nominal.gravity, uz_virtual)
        theta_ref = eq.virtual_pitch_reference(
            self.loop,
            gu,
            p.x - ref.position[0],
            p.vx - ref.velocity[0],
            ref.acceleration[0],
            p.phi,
            p.theta,
            p.psi,
        )
        phi_ref = eq.virtual_roll_reference(
            self.loop,
            gu,
            p.y - ref.position[1],
            p.vy - ref.velocity[1],
            ref.acceleration[1],
            p.theta,
            p.psi,
        )
        return phi_ref, theta_ref

    def angle_errors(self, p: PlantState, ref, phi_ref, theta_ref, phi_ref_rate, theta_ref_rate):
        """(e_φ, e_θ, e_ψ): angle minus reference, rate minus reference rate."""
        return (
            (p.phi - phi_ref, p.phi_rate - phi_ref_rate),
            (p.theta - theta_ref, p.theta_rate - theta_ref_rate),
            (p.psi - ref.yaw, p.psi_rate - ref.yaw_rate),
        )

    def applied_wrench(self, p: PlantState, actions, dist: DisturbanceSample) -> Wrench:
        """Control-signal disturbances, then eq 41 on the nominal vehicle."""
        uz_bar = actions[0] + dist.control_uz_bar
        thrust = eq.feedback_linearised_thrust(
            self.nominal.mass, self.nominal.gravity, uz_bar, p.phi, p.theta
        )
        return Wrench(
            thrust,
            actions[1] + dist.control_tau_phi,
            actions[2] + dist.control_tau_theta,
            actions[3] + dist.control_tau_psi,
        )

    # ------------------------------------------------------------------------ start-up, rhs

    def start_up(self, x0: np.ndarray) -> np.ndarray:
        """The initial closed-loop state with the filters at the values they filter, and
        every law's initial error recorded (eq 55's e(0))."""
        x = [float(v) for v in x0]
        p = self.seen(PlantState._make(x[:N_PLANT]))
        ref = self.reference(0.0)
        # A sampled plug-in's first sample is part of the start-up (the kernel's start-up pass
        # is its first sample pass): the filters start on its first held output.
        self._sampling = self.sample_steps > 0
        try:
            return self._start_up(x, p, ref)
        finally:
            self._sampling = False

    def _start_up(self, x: list, p: PlantState, ref) -> np.ndarray:
        if self.full_state is not None:
            state = np.zeros(self.n_plugin_states)
            self.full_state.start(list(p), reference_vector(ref), state)
            if self._sampling:
                self.full_state.update(0.0, list(p), reference_vector(ref), state)
            x[N_STATE:] = state.tolist()
            self.initial_errors = {}
            return np.array(x)
        errors = {"z": self.altitude_error(p, ref)}
        self.plugin_start(0, errors["z"], x)
        uz_bar = self.law(0, errors["z"], x, errors_now=errors).control
        x[F_UZ_BAR] = uz_bar
        phi_ref, theta_ref = self.virtual_references(p, ref, uz_bar)
        x[F_PHI_REF], x[F_THETA_REF] = phi_ref, theta_ref
        e_phi, e_theta, e_psi = self.angle_errors(p, ref, phi_ref, theta_ref, 0.0, 0.0)
        errors.update(phi=e_phi, theta=e_theta, psi=e_psi)
        for i, e in enumerate((e_phi, e_theta, e_psi), start=1):
            self.plugin_start(i, e, x)
            if self._sampling and isinstance(self.laws[SUBSYSTEMS[i]], PluginSubsystemLaw):
                self.law(i, e, x)  # its update, in place
        self.initial_errors = errors
        return np.array(x)

    def plugin_slice(self, index: int) -> slice:
        """Where subsystem ``index``'s plug-in states lie in the closed-loop state."""
        n = self.laws[SUBSYSTEMS[index]].n_states
        return slice(N_STATE + n * index, N_STATE + n * (index + 1))

    def plugin_start(self, index: int, error, x: list) -> None:
        """A plug-in's start at t = 0 sets its states from the initial error."""
        law = self.laws[SUBSYSTEMS[index]]
        if isinstance(law, PluginSubsystemLaw):
            where = self.plugin_slice(index)
            state = np.array(x[where], dtype=float)
            law.start(error, state)
            x[where] = state.tolist()

    def sample(self, t: float, state: np.ndarray) -> np.ndarray:
        """The closed-loop state after a sampled plug-in's update at the sample instant t:
        the errors as the right-hand side computes them, each law's ``update`` in subsystem
        order before its output (the compiled kernel's sample pass)."""
        self._sampling = True
        try:
            self.derivative(t, state)
        finally:
            self._sampling = False
        return np.array(self._last_x)

    def law(self, index: int, error, x, t: float = 0.0, errors_now=None) -> LawOutput:
        name = SUBSYSTEMS[index]
        law = self.laws[name]
        if isinstance(law, PluginSubsystemLaw):
            if self._sampling:
                where = self.plugin_slice(index)
                state = np.array(x[where], dtype=float)
                law.update(t, error, state)
                x[where] = state.tolist()
            return law(t, error, x[self.plugin_slice(index)])
        initial = self.initial_errors[name] if errors_now is None else errors_now[name]
        return law(error, initial, controller_states(x, index))

    def derivative(self, t: float, state: np.ndarray) -> tuple[np.ndarray, Sample]:
        """(dx/dt, the sample) at time t (s). :meth:`start_up` must have run."""
        x = state.tolist()
        self._last_x = x  # what a sample pass updated (sample)
        p = PlantState._make(x[:N_PLANT])
        m = self.seen(p)  # the controllers' and the outer loop's view (eq 41, 47-48)
        loop = self.loop
        ref = self.reference(t)
        dist = disturbance_values(self.terms, t)
        dx = [0.0] * len(x)
        if self.full_state is not None and self._sampling:
            plugin_state = np.array(x[N_STATE:], dtype=float)
            self.full_state.update(t, list(m), reference_vector(ref), plugin_state)
            x[N_STATE:] = plugin_state.tolist()
        if self.full_state is not None:
            actions, rates, diagnostics = self.full_state(
                t, list(m), reference_vector(ref), x[N_STATE:]
            )
            dx[N_STATE:] = rates
            zero = LawOutput(0.0, (), 0.0, 0.0)
            outputs = {name: zero for name in SUBSYSTEMS}
            return self.plant_stage(
                t, state, x, p, ref, dist, dx, actions, outputs, (0.0, 0.0, 0.0, 0.0),
                diagnostics,
            )  # fmt: skip

        if self.holding:  # between a digital controller's samples: what the last one computed
            actions, rates, outputs, references = self.held
            dx[CONTROLLER_OFFSET:ROTOR_OFFSET] = rates
            return self.plant_stage(
                t, state, x, p, ref, dist, dx, actions, outputs, references, ()
            )  # fmt: skip
        z_law = self.law(0, self.altitude_error(m, ref), x, t)
        uz_bar = z_law.control
        uz_filtered, phi_ref_filtered, theta_ref_filtered = (
            x[F_UZ_BAR],
            x[F_PHI_REF],
            x[F_THETA_REF],
        )
        uz_virtual = uz_filtered if loop.virtual_thrust == "filtered" else uz_bar
        tau = loop.filter_time_constant
        dx[F_UZ_BAR] = eq.first_order_rate(uz_bar, uz_filtered, tau)

        phi_ref, theta_ref = self.virtual_references(m, ref, uz_virtual)
        dx[F_PHI_REF] = phi_ref_rate = eq.first_order_rate(phi_ref, phi_ref_filtered, tau)
        dx[F_THETA_REF] = theta_ref_rate = eq.first_order_rate(theta_ref, theta_ref_filtered, tau)
        if loop.angle_rate_reference != "filtered":
            phi_ref_rate = theta_ref_rate = 0.0
        e_phi, e_theta, e_psi = self.angle_errors(
            m, ref, phi_ref, theta_ref, phi_ref_rate, theta_ref_rate
        )
        outputs = {
            "z": z_law,
            "phi": self.law(1, e_phi, x, t),
            "theta": self.law(2, e_theta, x, t),
            "psi": self.law(3, e_psi, x, t),
        }
        diagnostics: tuple[float, ...] = ()
        for i, name in enumerate(SUBSYSTEMS):
            if isinstance(self.laws[name], PluginSubsystemLaw):
                dx[self.plugin_slice(i)] = outputs[name].state_rates
                diagnostics += outputs[name].diagnostics
            else:
                c = CONTROLLER_OFFSET + 2 * i
                dx[c], dx[c + 1] = outputs[name].state_rates
        actions = (uz_bar, outputs["phi"].control, outputs["theta"].control, outputs["psi"].control)
        references = (phi_ref, theta_ref, phi_ref_rate, theta_ref_rate)
        if self.hold_steps:
            self.held = (actions, dx[CONTROLLER_OFFSET:ROTOR_OFFSET], outputs, references)
        return self.plant_stage(
            t, state, x, p, ref, dist, dx, actions, outputs, references, diagnostics
        )

    def plant_stage(self, t, state, x, p, ref, dist, dx, actions, outputs, references,
                    diagnostics):  # fmt: skip
        """From the control actions on: eq 41, the rotors, the plant (steps 4-6)."""
        phi_ref, theta_ref, phi_ref_rate, theta_ref_rate = references
        wrench = self.applied_wrench(self.seen(p), actions, dist)  # eq 41 on what is seen

        saturated, thrusts = False, ()
        if self.rotors is not None:
            n = self.n_rotors
            stage = rotor_stage(
                self.rotors, self.nominal, t, tuple(wrench), state[ROTOR_OFFSET : ROTOR_OFFSET + n]
            )
            wrench = Wrench(*stage.applied)
            saturated = bool(stage.saturated)
            thrusts = tuple(float(f) for f in stage.thrusts)
            dx[ROTOR_OFFSET : ROTOR_OFFSET + n] = [float(v) for v in stage.thrust_rates]

        attitude = Attitude(p.phi, p.theta, p.psi, p.phi_rate, p.theta_rate, p.psi_rate)
        ddx, ddy, ddz, ddphi, ddtheta, ddpsi = accelerations(self.plant, attitude, wrench)
        dx[:N_PLANT] = (
            p.vx, ddx + dist.accel_x,
            p.vy, ddy + dist.accel_y,
            p.vz, ddz + dist.accel_z,
            p.phi_rate, ddphi + dist.accel_phi,
            p.theta_rate, ddtheta + dist.accel_theta,
            p.psi_rate, ddpsi + dist.accel_psi,
        )  # fmt: skip

        sample = Sample(
            ref,
            phi_ref,
            theta_ref,
            phi_ref_rate,
            theta_ref_rate,
            actions,
            wrench,
            dist,
            outputs,
            saturated,
            thrusts,
            tuple(diagnostics),
            self.sensed,
        )
        return np.array(dx), sample

    def integrated_states(self) -> int:
        """How many leading states the integrator advances (rotor thrusts only with rotors,
        or when a plug-in's states follow them)."""
        if self.n_plugin_states > 0:
            return N_STATE + self.n_plugin_states
        return N_STATE if self.n_rotors > 0 else ROTOR_OFFSET

    def diverged(self, x: np.ndarray) -> str:
        """Why the state ``x`` ends the run ('' if it does not): the divergence test."""
        values = x[: self.integrated_states()].tolist()
        if not math.isfinite(sum(values)):  # a NaN or inf anywhere makes the sum non-finite
            return "nonfinite"
        p = PlantState._make(values[:N_PLANT])
        if abs(p.phi) >= math.pi / 2 or abs(p.theta) >= math.pi / 2:
            return "attitude"
        if max(abs(p.x), abs(p.y), abs(p.z)) > self.loop.position_bound:
            return "position"
        return ""


__all__ = ["ClosedLoop", "Sample", "N_PLANT"]
