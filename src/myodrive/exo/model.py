"""Wiring of the orthosis system: segment parameters for each task, the packed constants
the kernel reads, its start state, and the seeded noise and EMG carriers of a run."""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
from scipy import signal

from myodrive.errors import ParameterError
from myodrive.exo import laws, layout
from myodrive.exo.params import ControlParams, OrthosisParams, WearerParams
from myodrive.leg.anthropometry import leg
from myodrive.myo.geometry import DEFAULT_MUSCLES, moment_arm
from myodrive.recording import FloatArray
from myodrive.schedule import MultiRate

MUSCLES = ("RF", "VL", "ST")
TASKS = {"extension": layout.TASK_EXTENSION, "step": layout.TASK_STEP}
METHODS = {"dfc": layout.METHOD_DFC, "dhbm": layout.METHOD_DHBM}
ARM_GRID = np.linspace(0.0, 2.5, 501)


@dataclass(frozen=True)
class Calibration:
    """The controller's EMG-to-force parameters per muscle (RF, VL, ST): curvature A [1],
    maximum force [N] and the envelope it is reached at [mV]."""

    A: tuple[float, float, float]
    f_max_n: tuple[float, float, float]
    s_max_mv: tuple[float, float, float]

    @classmethod
    def true_of(cls, wearer: WearerParams) -> Calibration:
        """The wearer's true parameters (a perfect calibration, for tests)."""
        return cls(wearer.true_curvature, wearer.true_f_max_n, wearer.s_max_mv)

    def __post_init__(self) -> None:
        values = np.array([self.A, self.f_max_n, self.s_max_mv], dtype=float)
        if values.shape != (3, 3) or not np.isfinite(values).all():
            raise ParameterError("a calibration needs finite A, f_max, s_max for RF, VL, ST")
        if np.any(values[1] <= 0) or np.any(values[2] <= 0):
            raise ParameterError("calibrated f_max and s_max must be > 0")


def task_geometry(task: str, wearer: WearerParams) -> dict[str, float]:
    """Mass [kg], inertia [kg m^2], centre of mass [m], segment lengths [m] and the start
    and end flexion [rad] of a task, from the wearer's anthropometry (Winter 2009).

    extension: shank and foot (the foot's mass at the ankle) swing about the knee from
    hanging (90 deg) to nearly straight (10 deg). step: the body less the stepping leg's
    shank and foot rides on the hip; the shank and thigh turn about the ankle and hip
    (rods, an approximation); the knee starts as flexed as the step height requires with
    the trailing leg straight, and ends at 3 deg."""
    if task not in TASKS:
        raise ParameterError(f"unknown task {task!r}; known: {sorted(TASKS)}")
    thigh, shank, foot = leg(wearer.body_mass_kg, wearer.height_m)
    if task == "extension":
        mass = shank.mass_kg + foot.mass_kg
        com = (shank.mass_kg * shank.com_m + foot.mass_kg * shank.length_m) / mass
        inertia = shank.inertia_kgm2 + shank.mass_kg * shank.com_m**2
        inertia += foot.inertia_kgm2 + foot.mass_kg * shank.length_m**2
        start, end = math.radians(90.0), math.radians(10.0)
    else:
        mass = wearer.body_mass_kg - shank.mass_kg - foot.mass_kg
        com = 0.0
        inertia = shank.mass_kg * shank.length_m**2 / 3 + thigh.mass_kg * thigh.length_m**2 / 3
        ls, lt = shank.length_m, thigh.length_m
        h0 = ls + lt - wearer.step_height_m
        start = math.acos((h0 * h0 - ls * ls - lt * lt) / (2 * ls * lt))
        end = math.radians(3.0)
    return {
        "mass": mass,
        "inertia": inertia,
        "com": com,
        "shank": shank.length_m,
        "thigh": thigh.length_m,
        "start": start,
        "end": end,
    }


def muscle_arms() -> FloatArray:
    """Moment arms [m] of RF, VL, ST on :data:`ARM_GRID` (0-2.5 rad) from the myoprocessor's
    geometry (:mod:`myodrive.myo.geometry`)."""
    return np.vstack([moment_arm(DEFAULT_MUSCLES[m], ARM_GRID) for m in MUSCLES])


def pack(
    task: str,
    wearer: WearerParams,
    orthosis: OrthosisParams,
    control: ControlParams,
    calibration: Calibration,
    method: str = "dfc",
) -> FloatArray:
    """The kernel's packed constants (:data:`myodrive.exo.layout.N_P`,)."""
    if method not in METHODS:
        raise ParameterError(f"unknown method {method!r}; known: {sorted(METHODS)}")
    geo = task_geometry(task, wearer)
    p = np.zeros(layout.N_P)
    p[layout.P_TASK] = TASKS[task]
    p[layout.P_MASS], p[layout.P_INERTIA], p[layout.P_COM] = geo["mass"], geo["inertia"], geo["com"]
    p[layout.P_SHANK], p[layout.P_THIGH] = geo["shank"], geo["thigh"]
    p[layout.P_DAMP] = wearer.knee_damping_nms
    p[layout.P_TRAIL] = wearer.trailing_support if task == "step" else 0.0
    p[layout.P_PUSH] = wearer.push_off_s
    p[layout.P_SHARE_KNEE] = wearer.knee_share
    p[layout.P_ONSET], p[layout.P_DURATION] = wearer.onset_s, wearer.motion_s
    p[layout.P_TH_START], p[layout.P_TH_END] = geo["start"], geo["end"]
    p[layout.P_KFB], p[layout.P_DFB] = (
        wearer.feedback_stiffness_nm_per_rad,
        wearer.feedback_damping_nms,
    )
    p[layout.P_ADAPT], p[layout.P_PERC] = wearer.adaptation, wearer.perception_s
    p[layout.P_COCON], p[layout.P_TACT] = wearer.co_contraction, wearer.activation_s
    p[layout.P_SHARE_RF], p[layout.P_SHARE_VL] = wearer.extension_share
    p[layout.P_MOUNT_T], p[layout.P_MOUNT_S] = orthosis.thigh_mount_m, orthosis.shank_mount_m
    p[layout.P_MOUNT_D] = orthosis.mount_offset_m
    p[layout.P_KS], p[layout.P_BS] = (
        orthosis.strap_stiffness_n_per_m,
        orthosis.strap_damping_ns_per_m,
    )
    p[layout.P_FLIM], p[layout.P_VLIM] = orthosis.force_limit_n, orthosis.speed_limit_m_per_s
    p[layout.P_DRAG] = orthosis.clutch_drag_n
    p[layout.P_TMOTOR], p[layout.P_ENC] = orthosis.motor_lag_s, orthosis.encoder_step_m
    p[layout.P_FRANGE], p[layout.P_ASPAN] = orthosis.force_range_n, orthosis.angle_range_deg
    p[layout.P_TH_MIN], p[layout.P_TH_MAX] = orthosis.knee_min_deg, orthosis.knee_max_deg
    p[layout.P_SUPPORT], p[layout.P_LOOP] = control.support, control.torque_loop_s
    p[layout.P_RAMP], p[layout.P_STALE] = control.fault_ramp_s, control.stale_s
    p[layout.P_RATE], p[layout.P_SUB] = control.rate_hz, control.substeps
    p[layout.P_ENOISE] = wearer.emg_noise_mv
    p[layout.P_SPEED_FILTER] = control.speed_filter_s
    p[layout.P_METHOD] = METHODS[method]
    p[layout.P_ATTACHED] = 1.0 if control.dhbm_attached else 0.0
    # the two loops' periods as exact fractions of a second, the ratio a whole number
    schedule = MultiRate(
        {"low": Fraction(1) / Fraction(control.rate_hz), "high": control.dhbm_period_s}
    )
    ticks = Fraction(control.dhbm_period_s) * Fraction(control.rate_hz)
    if ticks.denominator != 1:
        raise ParameterError(f"the DHBM period {control.dhbm_period_s} s is not whole ticks")
    p[layout.P_HIGH_EVERY] = schedule.ratio("high") // schedule.ratio("low")
    p[layout.P_HORIZON] = control.dhbm_horizon_s
    p[layout.P_PID : layout.P_PID + 3] = control.position_pid
    p[layout.P_FNOISE], p[layout.P_ANOISE] = orthosis.force_noise_n, orthosis.angle_noise_deg
    for n in range(3):
        p[layout.P_TRUE + 3 * n : layout.P_TRUE + 3 * n + 3] = (
            wearer.true_curvature[n],
            wearer.true_f_max_n[n],
            wearer.s_max_mv[n],
        )
        p[layout.P_EST + 3 * n : layout.P_EST + 3 * n + 3] = (
            calibration.A[n],
            calibration.f_max_n[n],
            calibration.s_max_mv[n],
        )
    sos = signal.butter(2, 2.0, btype="low", fs=control.rate_hz, output="sos")[0]
    p[layout.P_SOS : layout.P_SOS + 5] = sos[0], sos[1], sos[2], sos[4], sos[5]
    return p


def initial_state(p: FloatArray, orthosis: OrthosisParams, arms: FloatArray) -> FloatArray:
    """Standing still at the task's start angle, adapted to the support: the wearer's
    muscles hold tau / (1 + a S) of the holding torque tau and the actuator, preloaded, the
    rest S times that (a = the wearer's adaptation, S = support; what they perceive is what
    the actuator gives); activations and envelope filters settled at these levels."""
    x = np.zeros(layout.N_X)
    theta = float(p[layout.P_TH_START])
    x[layout.X_TH] = theta
    x[layout.X_TH_LAST] = math.degrees(theta)
    x[layout.X_TH_PREV] = math.degrees(theta)
    x[layout.X_TARGET] = theta
    x[layout.X_F_OK_PREV] = x[layout.X_TH_OK_PREV] = 1.0
    hold = laws.task_terms(p, theta, 0.0, 0.0)[2]
    muscles = hold / (1.0 + p[layout.P_ADAPT] * p[layout.P_SUPPORT])
    assist = p[layout.P_SUPPORT] * muscles
    x[layout.X_PERC] = assist
    tension = assist / laws.moment_arm(p, theta)
    x[layout.X_XA] = orthosis.length_m(theta) - tension / p[layout.P_KS]
    x[layout.X_F_LAST] = tension
    shares = (p[layout.P_SHARE_RF] * muscles, p[layout.P_SHARE_VL] * muscles, 0.0)
    b0, _, b2, _, a2 = p[layout.P_SOS : layout.P_SOS + 5]
    for n in range(3):
        a, f_max, s_max = p[layout.P_TRUE + 3 * n : layout.P_TRUE + 3 * n + 3]
        arm = max(abs(laws.muscle_arm(arms, theta, n)), 1e-3)
        excitation = min(max(laws.inverse_force(shares[n] / arm, a, f_max), p[layout.P_COCON]), 1.0)
        x[layout.X_ACT + n] = excitation
        level = excitation * s_max  # the rectified EMG's mean [mV]
        # transposed direct form II at steady state under a constant input
        x[layout.X_ENV + 2 * n] = level * (1.0 - b0)
        x[layout.X_ENV + 2 * n + 1] = level * (b2 - a2)
    return x


def inputs(n_ticks: int, rate_hz: float, seed: int) -> tuple[FloatArray, FloatArray]:
    """(carrier (3, n), noise (5, n)): unit-variance EMG carriers band-limited to the
    electrodes' 20-450 Hz (4th-order Butterworth on white noise, rescaled to unit
    variance) and unit normals for the electrodes, load cell and Hall sensor."""
    if n_ticks <= 0:
        raise ParameterError("a run needs at least one tick")
    rng = np.random.default_rng(seed)
    white = rng.standard_normal((3, n_ticks + 1000))
    sos = signal.butter(4, [20.0, min(450.0, 0.45 * rate_hz)], "bandpass", fs=rate_hz, output="sos")
    carrier = signal.sosfilt(sos, white, axis=1)[:, 1000:]
    carrier /= carrier.std(axis=1, keepdims=True)
    return np.ascontiguousarray(carrier), rng.standard_normal((5, n_ticks))
