"""The flat array layout shared by the compiled kernel and the parameter classes.

Every offset into a parameter array, every kind code and every size the compiled code reads
lives here, once; the parameter modules (:mod:`rotorsmc.vehicle`, :mod:`rotorsmc.controllers`,
...) lay their ``to_array`` out with these names. The layout of a run itself (the workspace,
the counters, the plug-in sizes) is :mod:`rotorsmc.compiled.run_model`.
Only :mod:`rotorsmc.conventions` (the state and signal layout) is imported.
"""

from __future__ import annotations

from ..conventions import N_ROTORS_MAX

# ----------------------------------------------------------------------------- vehicle
PAPER, RIGID_BODY = 0, 1
"""Plant models (index into ``vehicle.PLANT_MODELS``)."""
# Layout of the flat parameter array handed to the kernels.
V_MASS, V_G, V_IXX, V_IYY, V_IZZ, V_IXY, V_IXZ, V_IYZ, V_A1 = range(9)
V_INV0 = 9  # 9 entries of the inverse inertia tensor, row-major
V_INV_MASS, V_INV_A1, V_INV_IYY = 18, 19, 20  # reciprocals (divisions are slow in the kernel)
N_VEHICLE_PARAMS = 21

# ----------------------------------------------------------------------------- controllers
PD_KIND, ISMC_KIND, RC_KIND = 0, 1, 2
N_CTRL_PARAMS = 24
# Row layouts (per subsystem).
P_KP, P_KD = 0, 1
# ISMC: kp, kd, G1, G2, rho, b, switching, boundary layer
I_G1, I_G2, I_RHO, I_B, I_SW, I_EPS = 2, 3, 4, 5, 6, 7
# RC
(
    C_T00,
    C_T01,
    C_T10,
    C_T11,
    C_R,
    C_Q1,
    C_Q2,
    C_B2,
    C_K1,
    C_K2,
    C_K3,
    C_RHO,
    C_C1,
    C_C2,
    C_C3,
    C_SW,
    C_EPS,
    C_INV,
) = range(18)

# ----------------------------------------------------------------------------- outer loop
N_ARCH_PARAMS = 11
(
    A_K1,
    A_K2,
    A_K3,
    A_K4,
    A_MAX_TILT,
    A_MIN_THRUST,
    A_POS_BOUND,
    A_RATE_FILTERED,
    A_FILTER_TAU,
    A_THRUST_FILTERED,
    A_INV_FILTER_TAU,
) = range(11)

# ----------------------------------------------------------------------------- tabulated signals
LINEAR, ZOH = range(2)
"""Interpolation codes (index into ``tabulated.INTERPOLATIONS``)."""
HOLD, ZERO, ERROR = range(3)
"""Outside-the-table codes (index into ``tabulated.OUTSIDE_MODES``)."""

# ----------------------------------------------------------------------------- references
HOVER, STEP, CIRCLE, HELIX, TABLE2, LISSAJOUS, REF_TABULATED = range(7)
"""Reference kinds (``reference.TABULATED`` is ``REF_TABULATED``)."""
N_REF_PARAMS = 12
# Output layout of reference_eval.
R_X, R_VX, R_AX, R_Y, R_VY, R_AY, R_Z, R_VZ, R_AZ, R_PSI, R_DPSI, R_DDPSI = range(12)
N_REF_OUT = 12
TAB_HEADER = 2 + N_REF_OUT  # rows, interpolation, then the column slot of each output (-1: none)

# ----------------------------------------------------------------------------- disturbances
(NONE, COSINE, SAWTOOTH, RANDOM_HOLD, CONSTANT, PULSE, BAND_LIMITED, TERM_TABULATED,
 DRYDEN) = range(9)  # fmt: skip
"""Disturbance term kinds (``disturbance.TABULATED`` is ``TERM_TABULATED``)."""
# Row layout of a compiled term.
D_KIND, D_CHANNEL, D_P0, D_P1, D_P2, D_P3, D_TABLE_START, D_TABLE_LEN = range(8)
N_TERM_COLS = 8
ANCHOR_STEPS = 1000
"""Steps between fresh evaluations of the carried phases."""

# ----------------------------------------------------------------------------- metrics
A_IAE, A_ITAE, A_ISE, A_ITSE = 0, 3, 6, 9
A_IAE_NORM, A_ITAE_NORM = 12, 13
A_E_IN, A_E_ACT, A_HP, A_SAT = 14, 18, 22, 26
A_PEAK_IN, A_PEAK_ACT, A_TV, A_PREV, A_HPY = 27, 31, 35, 39, 43
A_ROTOR_PEAK = 47
N_ACC = A_ROTOR_PEAK + N_ROTORS_MAX

# ----------------------------------------------------------------------------- rotors
# Layout of the flat rotor parameter array (kernel side: compiled/rotors.py).
(
    R_ENABLED,
    R_N,
    R_TAU,
    R_MAX_RATE,
    R_FAILED,
    R_FAIL_TIME,
    R_FRACTION,
    R_INFORMED,
    R_PRIORITY,
    R_NB0,
    R_NB1,
    R_F_MIN,
    R_MOTOR,
) = range(13)
N_ROTOR_PARAMS = 16
ALLOCATION_WORK_SIZE = 96
"""Length of the float64 scratch buffer ``allocate`` needs (any n <= N_ROTORS_MAX)."""
W_ROTOR_SCRATCH = 8 + 8 + ALLOCATION_WORK_SIZE  # command thrusts, actual thrusts, allocator work

# ----------------------------------------------------------------------------- sensing
# Layout of the flat sensing parameter array (rotorsmc.sensing.Sensing.compile; kernel side:
# compiled/sensing.py): a header, then one block of N_SC per measured plant state (state order),
# then a user's estimator's parameters (SE_ESTIMATOR_PARAMS of them).
SE_ENABLED, SE_RING = 0, 1  # SE_RING: the latency ring's length (steps)
SE_ESTIMATOR_STATES, SE_ESTIMATOR_PARAMS = 2, 3  # a user's estimator's sizes (0 without one)
SE_CHANNELS = 4
(
    SC_NOISE,  # white-noise standard deviation (the quantity's unit)
    SC_BIAS,  # the bias at t = 0
    SC_WALK,  # the bias random walk's standard deviation per sample (σ_w √Δt)
    SC_QUANT,  # quantisation step (0: none)
    SC_RATE,  # samples per integration step (≤ 1): sample j at the first step k with k·this ≥ j
    SC_DELAY,  # latency, whole steps
    SC_NOISE_AT,  # where its noise draw j is in the draw table, minus j (read where SC_NOISE > 0)
    SC_WALK_AT,  # where its walk draw j is, minus j (read where SC_WALK > 0)
    SC_ALPHA,  # the estimator's low-pass factor per step (1: the measurement as it is)
    SC_PERIOD,  # steps per sample, 1 / SC_RATE (a multiplication in the kernel, not a division)
) = range(10)
N_SC = 10
SENSED_CHANNELS = 12  # the plant state (conventions.STATE_NAMES)
SAMPLE_TOLERANCE = 1e-9
"""A sample instant or latency within this fraction of a step of a whole step counts as at it
(decimal rates and latencies that are whole steps within rounding)."""
N_SENSING_PARAMS = SE_CHANNELS + SENSED_CHANNELS * N_SC

# ----------------------------------------------------------------------------- the integrator
MAX_STAGES = 4
"""The most stages of an explicit tableau the kernel's workspace holds."""

# ----------------------------------------------------------------------------- run status
STATUS_COMPLETED, STATUS_NONFINITE, STATUS_ATTITUDE, STATUS_POSITION = 0, 1, 2, 3
STATUS_INTERRUPTED = 4
STATUS_FAILED = 5
