"""Rotor-level realism, beyond the paper: rotor thrusts instead of an ideal wrench.

The paper applies the wrench ``(u_z, τφ, τθ, τψ)`` directly (ideal actuators). With
``[rotors]`` in a scenario file the kernel turns the commanded wrench into thrusts a real
hexarotor could produce, lags them through its motors, fails a rotor if asked, and applies the
wrench those thrusts make::

    geometry     layouts and presets (hexa-X, hexa-+, from arms), the effectiveness matrix,
                 a rotor failure
    allocation   Allocator: minimum-norm thrusts within the limits, desaturation by Priority
    config       the scenario's [rotors] table (RotorConfig) and the kernel's arrays

The compiled stage (allocation, motor lag, failure) is :mod:`rotorsmc.compiled.rotors`; its
reference, read like the equations, is :mod:`rotorsmc.reference_model.rotors`.

Motors and failure
------------------
Each rotor's thrust follows its command through a first-order lag
``ḟ = (f_cmd - f) / τ_m``, optionally rate-limited
(:func:`~rotorsmc.compiled.rotors.motor_derivative`); the closed-loop state reserves
:data:`~rotorsmc.conventions.N_ROTORS_MAX` slots for these thrusts. A failed rotor produces
``remaining_fraction`` times its (lagged) thrust from the failure time on
(:func:`~rotorsmc.compiled.rotors.rotor_health`). An allocator that is told of the failure
(``RotorFailure.allocator_informed``) allocates with that rotor's column of ``B`` scaled by the
fraction (:func:`~rotorsmc.rotors.geometry.failed_effectiveness_matrix`), so the other rotors
make up for it; one that is not told keeps allocating for the healthy vehicle.

This package imports none of its modules on its own.
"""
