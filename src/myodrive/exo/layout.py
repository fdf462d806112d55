"""Memory layout of the orthosis kernel: indices of the packed constants (``P_*``), the
state (``X_*``) and the recorded fields, and the task codes."""

from __future__ import annotations

G_MS2 = 9.80665
TASK_EXTENSION, TASK_STEP = 0, 1
METHOD_DFC, METHOD_DHBM = 0, 1
# packed constants
(
    P_TASK,
    P_MASS,
    P_INERTIA,
    P_COM,
    P_SHANK,
    P_THIGH,
    P_DAMP,
    P_TRAIL,
    P_PUSH,
    P_ONSET,
    P_DURATION,
    P_TH_START,
    P_TH_END,
    P_KFB,
    P_DFB,
    P_ADAPT,
    P_PERC,
    P_COCON,
    P_TACT,
    P_SHARE_RF,
    P_SHARE_VL,
    P_MOUNT_T,
    P_MOUNT_S,
    P_MOUNT_D,
    P_KS,
    P_BS,
    P_FLIM,
    P_VLIM,
    P_TMOTOR,
    P_ENC,
    P_FRANGE,
    P_ASPAN,
    P_TH_MIN,
    P_TH_MAX,
    P_SUPPORT,
    P_LOOP,
    P_RAMP,
    P_STALE,
    P_RATE,
    P_SUB,
    P_ENOISE,
    P_FNOISE,
    P_ANOISE,
    P_SHARE_KNEE,
) = range(44)
P_TRUE = 44  # A, f_max, s_max of RF, VL, ST (the wearer's, hidden)
P_EST = 53  # A, f_max, s_max of RF, VL, ST (the controller's calibration)
P_SOS = 62  # envelope biquad b0 b1 b2 a1 a2
P_SPEED_FILTER = 67  # time constant of the knee-speed estimate [s]
P_METHOD = 68  # 0 Direct Force Control, 1 Dynamic Human Body Model
P_ATTACHED = 69  # DHBM: 1 = the model includes the actuator's torque
P_HIGH_EVERY = 70  # control ticks per high-level (body model) step
P_HORIZON = 71  # DHBM step [s]
P_PID = 72  # DHBM position loop: P [1/s], I [1/s^2], D [1]
P_DRAG = 75  # force the released clutch still passes [N]
N_P = 76
# state
(
    X_TH,
    X_OM,
    X_XA,
    X_VA,
    X_PERC,
    X_FAULT,
    X_FAULT_T,
    X_F_LAST,
    X_TH_LAST,
    X_F_AGE,
    X_TH_AGE,
    X_F_COUNT,
    X_TH_COUNT,
    X_EVENTS,
) = range(14)
X_ACT = 14  # 3 activations [fraction of s_max]
X_ENV = 17  # 3 x 2 biquad states
X_SPEED = 23  # knee speed estimated from the Hall sensor [rad/s]
X_TH_PREV = 24  # the previous valid Hall reading [deg]
X_TARGET = 25  # DHBM target flexion [rad]
X_PID_INT = 26  # DHBM position loop: integral [m s], last error [m]
X_PID_ERR = 27
X_ACCEL = 28  # knee acceleration estimated from the speed estimate [rad/s^2]
X_SPEED_PREV = 29
X_F_BAD = 30  # the load cell has failed (latched: not trusted again in the run)
X_TH_BAD = 31  # the Hall sensor has failed (latched)
X_F_OK_PREV = 32  # the load cell's last check passed (1) or not (0): fault onsets are logged
X_TH_OK_PREV = 33
X_RELEASED = 34  # the clutch is released (safe state reached)
X_F_AT_FAULT = 35  # the actuator's force when the safe state began [N]
X_L_PREV = 36  # safe state: the attachment length estimate [m] and its rate [m/s]
X_LDOT = 37
N_X = 38
# recorded fields
FIELDS = (
    "time_s",
    "knee_flexion_deg",
    "knee_measured_deg",
    "intended_flexion_deg",
    "emg_torque_nm",
    "muscle_torque_nm",
    "actuator_torque_nm",
    "actuator_measured_nm",
    "support_torque_nm",
    "support",
    "actuator_force_n",
    "motor_speed_m_per_s",
    "step_reaction_n",
    "envelope_rf_mv",
    "envelope_vl_mv",
    "envelope_st_mv",
    "excitation_rf",
    "excitation_vl",
    "excitation_st",
    "fault",
    "target_flexion_deg",
    "clutch_released",
)
N_FIELDS = len(FIELDS)
EMG_STEP_MV = 10.0 / 4096  # 12-bit ADC over +-5 V after the electrodes' x1000 gain
