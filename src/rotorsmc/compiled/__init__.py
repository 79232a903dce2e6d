"""The compiled (numba) side of rotorsmc: every ``@njit`` function the kernel reaches and the
flat array layout it reads (:mod:`rotorsmc.compiled.layout`).

The modules mirror :mod:`rotorsmc.reference_model` file for file:
:mod:`~rotorsmc.compiled.plant` (eq 1-3), :mod:`~rotorsmc.compiled.outer_loop` (eq 41, 47-48),
:mod:`~rotorsmc.compiled.laws` (the control laws), :mod:`~rotorsmc.compiled.signals`
(references and tabulated segments), :mod:`~rotorsmc.compiled.disturbances` (the disturbance
terms), :mod:`~rotorsmc.compiled.rotors` (allocation and motors),
:mod:`~rotorsmc.compiled.closed_loop` (the right-hand side), :mod:`~rotorsmc.compiled.runner`
(the fixed-step driver, with :mod:`~rotorsmc.compiled.stepper` and
:mod:`~rotorsmc.compiled.logging`) and :mod:`~rotorsmc.compiled.metrics`; besides them
:mod:`~rotorsmc.compiled.run_model` (a run's layout: RunModel, its offsets, the function from a
scenario to it), :mod:`~rotorsmc.compiled.trig` and :mod:`~rotorsmc.compiled.filters`.
They import one another, :mod:`rotorsmc.conventions` and nothing else of the package (no
parameter class, no validation, no error messages), so the kernel's cache key
(``_numba_cache.closure_stamp``) is the compiled code and its layout only: editing a message or
a check in a parameter module recompiles nothing. The parameter modules (``vehicle``,
``controllers``, ``reference``, ...) import their layout from here; nothing re-exports the
compiled functions.

This file imports nothing: importing one of its modules loads only what that module needs.
"""
