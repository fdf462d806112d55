"""Memory layout shared by the compiled kernels: indices of the packed robot constants
(``R_*``), run settings (``S_*``), state rows (``X_*``), per-tick scratch rows (``W_*``)
and recorded fields (``F_*``).

State and scratch arrays are flat: ``N_STATE`` (or ``N_WORK``) rows of ``LANES`` lanes,
element ``row * LANES + lane``, so that rows lie a constant stride apart and the physics
step vectorises across lanes.
"""

from __future__ import annotations

# Packed robot constants (RobotParams.packed).
(
    R_PSUP,
    R_RIPPLE,
    R_RIPPLE_HZ,
    R_RT,
    R_N,
    R_QIN,
    R_QEX,
    R_B,
    R_TON,
    R_TOFF,
    R_AREA,
    R_A,
    R_BT,
    R_K,
    R_COS2,
    R_V0,
    R_VDEAD,
    R_L0,
    R_ARM,
    R_EMIN,
    R_I,
    R_C,
    R_FRIC,
    R_FSMOOTH,
    R_THMIN,
    R_THMAX,
    R_TH0,
    R_TH0SD,
    R_PNOISE,
    R_PSTEP,
    R_ANOISE,
    R_ASTEP,
    R_SUB,
    R_PATM,
) = range(34)
# Run settings (not fitted).
S_FS_TICK, S_THR_LEV, S_THR_DEP, S_RELEASE, S_HOLD_TICKS, S_PULSE_MAX_S, S_PWM_STEPS = range(7)
N_SETTINGS = 7
# State: angle [rad], speed [rad/s], BPA pressures [Pa abs], valves open (0/1) and how long
# their command has differed [physics steps] (valve order: inlet levator, inlet depressor,
# exhaust levator, exhaust depressor), spike detector, spike area
# [mV s], pulse onset [physics steps], last commanded tick, sine and cosine of the supply
# ripple's phase, measured pressures [kPa gauge].
X_TH, X_OM, X_P, X_VALVE, X_WAITED, X_SPK, X_AREA, X_ONSET, X_LAST, X_PHASE, X_PM = (
    0,
    1,
    2,
    4,
    8,
    12,
    14,
    16,
    18,
    20,
    22,
)
N_STATE = 24
# Recorded fields per tick.
(F_PIN, F_DUTY, F_P, F_ANGLE, F_ANGLE_MEAS, F_INLET, F_EXHAUST, F_SUPPLY, F_COMMAND) = (
    0,
    2,
    4,
    6,
    7,
    8,
    10,
    12,
    13,
)
N_FIELDS = 15
FIELD_NAMES = (
    "input_pressure_levator_kpa",
    "input_pressure_depressor_kpa",
    "duty_levator",
    "duty_depressor",
    "pressure_levator_kpa",
    "pressure_depressor_kpa",
    "angle_deg",
    "angle_measured_deg",
    "inlet_open_levator",
    "inlet_open_depressor",
    "exhaust_open_levator",
    "exhaust_open_depressor",
    "supply_kpa",
    "inlet_command_levator",
    "inlet_command_depressor",
)
KIND_PULSE = 1
NO_ONSET = -1.0e18


# Per-tick scratch rows (N_WORK rows of LANES lanes).
# Duties, exhaust duties, pulse lengths [s], pulse mode (0/1), supply [Pa abs], then each
# valve's command over the tick (its value at the start, for how long [physics steps], its
# value after) and plan (open at the start, two toggle instants [physics steps]).
(
    W_DUTY,
    W_EXHAUST,
    W_LIMIT,
    W_PULSE,
    W_SUPPLY,
    W_COMMAND_START,
    W_COMMAND_LENGTH,
    W_COMMAND_END,
    W_START_OPEN,
    W_TOGGLE1,
    W_TOGGLE2,
) = (0, 2, 4, 6, 8, 9, 13, 17, 21, 25, 29)
N_WORK = 33
N_VALVES = 4
LANES = 16  # lanes per kernel call and row stride of the state: a multiple of the SIMD width


def at(row: int, lane: int) -> int:
    """Flat index of (row, lane) in a state or scratch array."""
    return row * LANES + lane
