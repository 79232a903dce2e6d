"""The reference model: the whole closed loop written for reading, the source of truth.

One short function per equation, named after what it computes, with the equation number in
its docstring: the plant (eq 1-3, :mod:`.plant`), eq 41 and the virtual loops of eq 47-48
(:mod:`.outer_loop`), the PD, ISMC and RC laws (:mod:`.laws`), the references and disturbance
terms (:mod:`.signals`), the rotor stage (:mod:`.rotors`), the closed loop that joins them
(:mod:`.closed_loop`), the fixed-step driver (:mod:`.runner`) and the metrics (:mod:`.metrics`).
No numba, no precomputed reciprocals, no carried phases, no kind codes.

The compiled kernel (:mod:`rotorsmc.compiled`) is an optimisation of this model; the test suite
holds the two together (tests/test_differential.py). Run it with
``rotorsmc.simulate(scenario, backend="reference")`` or ``rotorsmc simulate --backend reference``.
"""

from .closed_loop import ClosedLoop, Sample
from .runner import simulate_reference

__all__ = ["ClosedLoop", "Sample", "simulate_reference"]
