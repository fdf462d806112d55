"""The knee orthosis, its wearer and Direct Force Control as one compiled 1 kHz tick.

:func:`tick` advances wearer, orthosis and controller by one control period: the wearer's
neuromotor model turns the intended motion into muscle excitations and EMG; the controller
(myoprocessor envelope -> forces -> knee torque, T_supp = S x T_knee, P control of the
actuator's speed on E = T_supp - T_actuator, the safety layer of :mod:`myodrive.exo.safety`)
reads the sampled EMG and sensors; the physics (knee, straps, slip clutch,
velocity-servoed actuator) runs ``substeps`` steps. The batch runner and the streaming
runner both call it, so they give the same numbers. All state is the flat array ``x``
(indices ``X_*``), all constants the packed ``p`` (indices ``P_*``,
:func:`myodrive.exo.model.pack`).

Knee angle: flexion [rad], 0 = straight; torques: extension positive [N m]; actuator force:
tension positive [N] (the actuator spans the back of the knee, so pushing extends it; its
torque is always force x moment arm, the arm dL/dtheta).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from myodrive.adc import quantise
from myodrive.exo.laws import (
    force,
    inverse_force,
    min_jerk,
    moment_arm,
    mount_length,
    muscle_arm,
    simulate_knee,
    task_terms,
)
from myodrive.exo.layout import (
    EMG_STEP_MV,
    METHOD_DHBM,
    N_FIELDS,
    P_ADAPT,
    P_ANOISE,
    P_ASPAN,
    P_ATTACHED,
    P_BS,
    P_COCON,
    P_DAMP,
    P_DFB,
    P_DRAG,
    P_DURATION,
    P_ENC,
    P_ENOISE,
    P_EST,
    P_FLIM,
    P_FNOISE,
    P_FRANGE,
    P_HIGH_EVERY,
    P_HORIZON,
    P_KFB,
    P_KS,
    P_LOOP,
    P_METHOD,
    P_ONSET,
    P_PERC,
    P_PID,
    P_RATE,
    P_SHARE_RF,
    P_SHARE_VL,
    P_SOS,
    P_SPEED_FILTER,
    P_STALE,
    P_SUB,
    P_SUPPORT,
    P_TACT,
    P_TASK,
    P_TH_END,
    P_TH_MAX,
    P_TH_MIN,
    P_TH_START,
    P_TMOTOR,
    P_TRUE,
    P_VLIM,
    TASK_STEP,
    X_ACCEL,
    X_ACT,
    X_ENV,
    X_F_AGE,
    X_F_COUNT,
    X_F_LAST,
    X_FAULT,
    X_OM,
    X_PERC,
    X_PID_ERR,
    X_PID_INT,
    X_RELEASED,
    X_SPEED,
    X_SPEED_PREV,
    X_TARGET,
    X_TH,
    X_TH_AGE,
    X_TH_COUNT,
    X_TH_LAST,
    X_TH_PREV,
    X_VA,
    X_XA,
)
from myodrive.exo.safety import log_faults, safe_command, sensor_ok


@numba.njit(cache=True, error_model="numpy")
def _wearer(x, p, arms, t, carrier, noise, emg, excitation):
    """The wearer's neuromotor model at time t: intended motion, the torque an internal
    model of the unassisted task asks for, feedback on the error, less the assistance once
    perceived; shared among the muscles (never below the co-contraction baseline), inverted
    through the true EMG-to-force curves into excitations, and sampled as EMG (a Gaussian
    carrier whose rectified mean is the excitation x s_max, electrode noise, the 12-bit ADC)
    [mV]. Returns the intended angle."""
    theta, omega = x[X_TH], x[X_OM]
    want, want_v, want_a = min_jerk(t, p[P_ONSET], p[P_DURATION], p[P_TH_START], p[P_TH_END])
    inertia, bias, gravity, _ = task_terms(p, want, want_v, t)
    need = gravity - p[P_DAMP] * want_v - inertia * want_a - bias
    drive = need + p[P_KFB] * (theta - want) + p[P_DFB] * (omega - want_v)
    drive -= p[P_ADAPT] * x[X_PERC]
    torques = np.zeros(3)
    if drive >= 0.0:
        torques[0] = p[P_SHARE_RF] * drive
        torques[1] = p[P_SHARE_VL] * drive
    else:
        torques[2] = -drive
    for n in range(3):
        arm = abs(muscle_arm(arms, theta, n))
        a, f_max, s_max = p[P_TRUE + 3 * n], p[P_TRUE + 3 * n + 1], p[P_TRUE + 3 * n + 2]
        e = inverse_force(torques[n] / max(arm, 1e-3), a, f_max)
        excitation[n] = min(max(e, p[P_COCON]), 1.0)  # co-contraction: the least drive
        raw = s_max * excitation[n] * carrier[n] * math.sqrt(math.pi / 2) + noise[n]
        emg[n] = quantise(raw, EMG_STEP_MV, -5.0, 5.0)
    return want


@numba.njit(cache=True, error_model="numpy")
def _envelope(x, p, emg, envelopes):
    """The myoprocessor's envelope: full-wave rectification, 2nd-order Butterworth 2 Hz
    (transposed direct form II, state in ``x``) [mV]."""
    b0, b1, b2, a1, a2 = p[P_SOS], p[P_SOS + 1], p[P_SOS + 2], p[P_SOS + 3], p[P_SOS + 4]
    for n in range(3):
        v = abs(emg[n])
        z1, z2 = X_ENV + 2 * n, X_ENV + 2 * n + 1
        y = b0 * v + x[z1]
        x[z1] = b1 * v - a1 * y + x[z2]
        x[z2] = b2 * v - a2 * y
        envelopes[n] = max(y, 0.0)


@numba.njit(cache=True, error_model="numpy")
def emg_torque(p, arms, envelopes, theta):
    """Knee torque [N m] the controller reads from the envelopes with its calibration."""
    total = 0.0
    for n in range(3):
        a, f_max, s_max = p[P_EST + 3 * n], p[P_EST + 3 * n + 1], p[P_EST + 3 * n + 2]
        total += muscle_arm(arms, theta, n) * force(min(envelopes[n], s_max), s_max, a, f_max)
    return total


@numba.njit(cache=True, error_model="numpy")
def dhbm_target(p, theta, omega, torque, other):
    """The Dynamic Human Body Model's step: the controller's body model simulated
    ``P_HORIZON`` ahead from the measured flexion [rad] and speed [rad/s] under the knee
    torque [N m] and the other generalised force [N m] held constant
    (:func:`simulate_knee`); the model carries the whole body weight, the other force
    (the trailing leg's contact) coming from inverse dynamics."""
    theta = simulate_knee(p, theta, omega, torque, other, p[P_HORIZON], 1e9)[0]
    return min(max(theta, math.radians(p[P_TH_MIN])), math.radians(p[P_TH_MAX]))


@numba.njit(cache=True, error_model="numpy")
def _position_loop(x, p, target_m, position_m, rate):
    """PID of the actuator's length [m] (encoder reading) toward the DHBM target's
    attachment distance; returns the commanded speed [m/s], the integral held within the
    speed limit (anti-windup)."""
    error = target_m - position_m
    integral = x[X_PID_INT] + error / rate
    limit = p[P_VLIM] / max(p[P_PID + 1], 1e-9)
    x[X_PID_INT] = min(max(integral, -limit), limit)
    command = p[P_PID] * error + p[P_PID + 1] * x[X_PID_INT]
    command += p[P_PID + 2] * (error - x[X_PID_ERR]) * rate
    x[X_PID_ERR] = error
    return command


@numba.njit(cache=True, error_model="numpy")
def tick(x, p, arms, k, carrier, noise, faults, emg_in, events, out):
    """Advance wearer, orthosis and controller by control tick k (1 / rate seconds).

    ``carrier`` (3,) unit-variance EMG carriers, ``noise`` (5,) unit normals (3 electrodes,
    load cell, Hall sensor), ``faults`` (4,) injected this tick (force NaN, force stale,
    angle NaN, angle stale; 1 = on), ``emg_in`` (3,) EMG [mV] the controller reads instead
    of the wearer's where finite (to test it with any EMG); ``events`` (n, 3) receives
    (tick, sensor 0 = force / 1 = angle, kind 0 = NaN / 1 = stale) of each fault raised;
    fills ``out`` (N_FIELDS,)."""
    rate = p[P_RATE]
    t = k / rate
    emg = np.zeros(3)
    excitation = np.zeros(3)
    envelopes = np.zeros(3)
    elec = np.array([noise[0], noise[1], noise[2]]) * p[P_ENOISE]
    want = _wearer(x, p, arms, t, carrier, elec, emg, excitation)
    # sensors: load cell and Hall angle through 12-bit ADCs, with counters for staleness
    theta, omega = x[X_TH], x[X_OM]
    arm_true = moment_arm(p, theta)
    length = mount_length(p, theta)
    tension = p[P_KS] * (length - x[X_XA]) + p[P_BS] * (arm_true * omega - x[X_VA])
    f_step = 2 * p[P_FRANGE] / 4096
    force_read = quantise(tension + p[P_FNOISE] * noise[3], f_step, -p[P_FRANGE], p[P_FRANGE])
    a_step = p[P_ASPAN] / 4096
    angle_read = quantise(
        math.degrees(theta) + p[P_ANOISE] * noise[4], a_step, -p[P_ASPAN] / 2, p[P_ASPAN]
    )
    x_encoder = quantise(x[X_XA], p[P_ENC], -1.0, 1.0)
    force_count = x[X_F_COUNT] + (0.0 if faults[1] > 0 else 1.0)
    angle_count = x[X_TH_COUNT] + (0.0 if faults[3] > 0 else 1.0)
    if faults[0] > 0:
        force_read = math.nan
    if faults[2] > 0:
        angle_read = math.nan
    stale = p[P_STALE] * rate
    force_ok = sensor_ok(x, force_read, force_count, X_F_LAST, X_F_AGE, X_F_COUNT, stale)
    angle_ok = sensor_ok(x, angle_read, angle_count, X_TH_LAST, X_TH_AGE, X_TH_COUNT, stale)
    log_faults(x, k, t, force_ok, angle_ok, force_read, angle_read, events)
    # controller: myoprocessor, Direct Force Control, safety
    for n in range(3):
        if math.isfinite(emg_in[n]):
            emg[n] = emg_in[n]
    _envelope(x, p, emg, envelopes)
    theta_meas = math.radians(x[X_TH_LAST])
    t_knee = emg_torque(p, arms, envelopes, theta_meas)
    support = p[P_SUPPORT]
    v_safe = 0.0
    if x[X_FAULT] > 0.0:  # the safe state: the controller below is overridden
        v_safe, share = safe_command(x, p, t, x_encoder, rate)
        support *= share
    t_supp = support * t_knee
    th_min, th_max = math.radians(p[P_TH_MIN]), math.radians(p[P_TH_MAX])
    margin = math.radians(5.0)
    if t_supp > 0.0:  # extension support fades within 5 deg of the extension stop
        t_supp *= min(max((theta_meas - th_min) / margin, 0.0), 1.0)
    else:
        t_supp *= min(max((th_max - theta_meas) / margin, 0.0), 1.0)
    arm_meas = moment_arm(p, theta_meas)
    t_act_meas = arm_meas * x[X_F_LAST]
    # the knee's speed from the Hall readings, low-passed (the quantisation is 0.04 deg)
    step_speed = math.radians(x[X_TH_LAST] - x[X_TH_PREV]) * rate
    x[X_SPEED] += (step_speed - x[X_SPEED]) / (1.0 + p[P_SPEED_FILTER] * rate)
    x[X_TH_PREV] = x[X_TH_LAST]
    step_accel = (x[X_SPEED] - x[X_SPEED_PREV]) * rate
    x[X_ACCEL] += (step_accel - x[X_ACCEL]) / (1.0 + p[P_SPEED_FILTER] * rate)
    x[X_SPEED_PREV] = x[X_SPEED]
    if p[P_METHOD] == METHOD_DHBM:
        if k % int(p[P_HIGH_EVERY]) == 0:  # the high-level loop: the body model, 100 Hz
            model_torque = t_knee + t_act_meas if p[P_ATTACHED] > 0 else (1 + support) * t_knee
            other = 0.0
            if p[P_TASK] == TASK_STEP:  # the contact force from inverse dynamics, held
                inertia, bias, gravity, _ = task_terms(p, theta_meas, x[X_SPEED], 1e9)
                other = inertia * x[X_ACCEL] + bias - gravity + p[P_DAMP] * x[X_SPEED]
                other += t_knee + t_act_meas
            x[X_TARGET] = dhbm_target(p, theta_meas, x[X_SPEED], model_torque, other)
        v_cmd = _position_loop(x, p, mount_length(p, x[X_TARGET]), x_encoder, rate)
    else:
        # P control of the speed, its gain inverting the torque rate -r k v of the straps,
        # plus the speed at which the attachments move with the knee (so that it follows)
        v_cmd = -(t_supp - t_act_meas) / (arm_meas * p[P_KS] * p[P_LOOP])
        v_cmd += arm_meas * x[X_SPEED]
    if x[X_FAULT] > 0.0:
        v_cmd = v_safe
    limit = 0.95 * p[P_FLIM]  # near the clutch's force, no motion that adds force
    force_rate = -v_cmd  # tension grows as the actuator shortens
    if (x[X_F_LAST] > limit and force_rate > 0.0) or (x[X_F_LAST] < -limit and force_rate < 0.0):
        v_cmd = 0.0
    v_cmd = min(max(v_cmd, -p[P_VLIM]), p[P_VLIM])
    clutch = p[P_DRAG] if x[X_RELEASED] > 0.0 else p[P_FLIM]
    # physics: substeps of the knee, straps, slip clutch and velocity servo
    n_sub = int(p[P_SUB])
    dt = 1.0 / (rate * n_sub)
    muscle = 0.0
    reaction = 0.0
    for _ in range(n_sub):
        for n in range(3):
            x[X_ACT + n] += dt * (excitation[n] - x[X_ACT + n]) / p[P_TACT]
        theta, omega = x[X_TH], x[X_OM]
        muscle = 0.0
        for n in range(3):
            a, f_max, s_max = p[P_TRUE + 3 * n], p[P_TRUE + 3 * n + 1], p[P_TRUE + 3 * n + 2]
            muscle += muscle_arm(arms, theta, n) * force(x[X_ACT + n] * s_max, s_max, a, f_max)
        arm_true = moment_arm(p, theta)
        tension = p[P_KS] * (mount_length(p, theta) - x[X_XA])
        tension += p[P_BS] * (arm_true * omega - x[X_VA])
        if abs(tension) > clutch:  # the slip clutch gives way (released: the rod slides)
            target = math.copysign(clutch, tension)
            x[X_XA] += (tension - target) / p[P_KS]
            tension = target
        inertia, bias, gravity, weight = task_terms(p, theta, omega, t)
        tau = muscle + arm_true * tension
        accel = (gravity - bias - tau - p[P_DAMP] * omega) / inertia
        omega += dt * accel
        theta += dt * omega
        if theta <= th_min:
            theta, omega = th_min, max(omega, 0.0)
        if theta >= th_max:
            theta, omega = th_max, min(omega, 0.0)
        x[X_TH], x[X_OM] = theta, omega
        x[X_VA] += dt * (v_cmd - x[X_VA]) / p[P_TMOTOR]
        x[X_XA] += dt * x[X_VA]
        x[X_PERC] += dt * (arm_true * tension - x[X_PERC]) / p[P_PERC]
        reaction = weight
    out[0] = t
    out[1] = math.degrees(x[X_TH])
    out[2] = x[X_TH_LAST]
    out[3] = math.degrees(want)
    out[4] = t_knee
    out[5] = muscle
    out[6] = arm_true * tension
    out[7] = t_act_meas
    out[8] = t_supp
    out[9] = support
    out[10] = tension
    out[11] = x[X_VA]
    out[12] = reaction
    for n in range(3):
        out[13 + n] = envelopes[n]
        out[16 + n] = excitation[n]
    out[19] = x[X_FAULT]
    out[20] = math.degrees(x[X_TARGET])
    out[21] = x[X_RELEASED]


@numba.njit(cache=True, error_model="numpy")
def run(x, p, arms, carrier, noise, faults, emg_in, events):
    """All ticks of a run: ``carrier`` (3, n), ``noise`` (5, n), ``faults`` (4, n),
    ``emg_in`` (3, n); returns the recorded fields (n, N_FIELDS)."""
    n = carrier.shape[1]
    record = np.zeros((n, N_FIELDS))
    out = np.zeros(N_FIELDS)
    for k in range(n):
        tick(x, p, arms, k, carrier[:, k], noise[:, k], faults[:, k], emg_in[:, k], events, out)
        record[k] = out
    return record
