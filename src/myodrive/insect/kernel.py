"""The compiled simulation of the robot joint under a transform, one 559 Hz tick at a time.

:func:`tick` advances L independent lanes (parameter sets) by one control tick
(``substeps`` physics steps): sensors, transform, PWM and valves, BPA pressures and forces,
joint mechanics. The batch kernel :func:`simulate_batch` runs lanes of parameter sets and
the streaming runner (:mod:`myodrive.insect.stream`) one lane, both through :func:`tick`, so
they give the same trajectories. Constants arrive packed (:meth:`RobotParams.packed`,
indices ``R_*``); the state is an explicit array ``(N_STATE, L)`` (rows ``X_*``), one column
per lane, so the physics step is a branch-free loop over contiguous lanes that the compiler
vectorises.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from myodrive.insect.physics import (
    gaussian,
    gaussian_pair,
    quantise,
)
from myodrive.insect.transform import (
    COL_CONTROLLER_GAIN,
    COL_INPUT_GAIN,
    COL_LEAK_HOLD,
    COL_LEAK_RELEASE,
    COL_PULSE_GAIN,
)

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
S_FS_TICK, S_THR_LEV, S_THR_DEP, S_RELEASE, S_HOLD_TICKS, S_PULSE_MAX_S = range(6)
N_SETTINGS = 6
# State.
X_TH, X_OM, X_P, X_INV, X_INC, X_EXV, X_EXC, X_SPK, X_AREA, X_ONSET, X_LAST, X_PHASE, X_PM = (
    0,
    1,
    2,
    4,
    6,
    8,
    10,
    12,
    14,
    16,
    18,
    20,
    21,
)
N_STATE = 23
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


# Per-tick scratch rows, (N_WORK, L).
(W_DUTY, W_EXHAUST, W_LIMIT, W_PULSE, W_SUPPLY, W_COMMANDED, W_OPEN_IN, W_OPEN_EX) = (
    0,
    2,
    4,
    6,
    8,
    9,
    11,
    13,
)
N_WORK = 15
NJIT = {"cache": True, "error_model": "numpy"}
INLINE = {"cache": True, "error_model": "numpy", "inline": "always"}


@numba.njit(**NJIT)
def initial_state(robot: np.ndarray, seed: np.uint64, noise: bool) -> np.ndarray:
    """One lane's state (N_STATE,) at the start of an evaluation: at rest, both BPAs at
    atmospheric pressure, the start angle spread by noise."""
    state = np.zeros(N_STATE)
    spread = robot[R_TH0SD] * gaussian(seed, 0, 7) if noise else 0.0
    state[X_TH] = min(max(robot[R_TH0] + spread, robot[R_THMIN]), robot[R_THMAX])
    state[X_P] = robot[R_PATM]
    state[X_P + 1] = robot[R_PATM]
    state[X_ONSET] = NO_ONSET
    state[X_ONSET + 1] = NO_ONSET
    state[X_LAST] = -1.0e9
    state[X_LAST + 1] = -1.0e9
    state[X_PHASE] = 2.0 * math.pi * (0.5 + 0.5 * math.erf(gaussian(seed, 0, 6))) if noise else 0.0
    return state


@numba.njit(**INLINE)
def _transform(S, blocks, lane, kind, settings, x, forced_in, forced_ex, m, k, n_sub, out):  # type: ignore[no-untyped-def]
    """One muscle's transform for tick k: (inlet duty, exhaust duty, pulse length [s]).

    standard / dynamic: duty = clip(K_c (K_in x - p_measured), 0, 1), one way;
    pulse: threshold detection, pulse length = pulse gain x the spike's area so far.
    The exhaust duty is the hold leak while the muscle was commanded within ``hold``
    ticks, else the release leak (equal for the constant-leak transforms).
    """
    fs_tick = settings[S_FS_TICK]
    p_in = blocks[lane, m, COL_INPUT_GAIN] * x
    out[lane, F_PIN + m] = p_in
    duty = 0.0
    limit = 0.0
    if kind == KIND_PULSE and forced_in < 0.0:
        threshold = settings[S_THR_LEV] if m == 0 else settings[S_THR_DEP]
        value = abs(x)
        if S[X_SPK + m, lane] < 0.5:
            if value >= threshold:
                S[X_SPK + m, lane] = 1.0
                S[X_ONSET + m, lane] = k * n_sub
                S[X_AREA + m, lane] = value / fs_tick
        elif value >= settings[S_RELEASE] * threshold:
            S[X_AREA + m, lane] += value / fs_tick
        else:
            S[X_SPK + m, lane] = 0.0
        out[lane, F_PIN + m] = S[X_AREA + m, lane] if S[X_SPK + m, lane] > 0.5 else 0.0
        limit = min(blocks[lane, m, COL_PULSE_GAIN] * S[X_AREA + m, lane], settings[S_PULSE_MAX_S])
    elif forced_in >= 0.0:
        duty = forced_in
    else:
        error = p_in - S[X_PM + m, lane]
        duty = min(max(blocks[lane, m, COL_CONTROLLER_GAIN] * error, 0.0), 1.0)
    active = (k - S[X_LAST + m, lane]) <= settings[S_HOLD_TICKS]
    leak = blocks[lane, m, COL_LEAK_HOLD] if active else blocks[lane, m, COL_LEAK_RELEASE]
    exhaust = forced_ex if forced_ex >= 0.0 else leak
    return duty, exhaust, limit


@numba.njit(**INLINE)
def _begin_tick(
    S, W, blocks, lane, kind, settings, robot, x_lev, x_dep, forced, k, seed, noise, out
):  # type: ignore[no-untyped-def]
    """Sensors and transform of one lane at the start of tick k; returns the measured angle."""
    n_sub = int(robot[R_SUB])
    patm = robot[R_PATM]
    n0 = n1 = n2 = 0.0
    if noise:
        n0, n1 = gaussian_pair(seed, k, 0)
        n2, _ = gaussian_pair(seed, k, 1)
    S[X_PM, lane] = quantise(
        (S[X_P, lane] - patm) * 1e-3 + robot[R_PNOISE] * n0, robot[R_PSTEP], 0.0, 1000.0
    )
    S[X_PM + 1, lane] = quantise(
        (S[X_P + 1, lane] - patm) * 1e-3 + robot[R_PNOISE] * n1, robot[R_PSTEP], 0.0, 1000.0
    )
    angle = math.degrees(S[X_TH, lane])
    measured = quantise(angle + robot[R_ANOISE] * n2, robot[R_ASTEP], -180.0, 360.0)
    out[lane, F_ANGLE] = angle
    out[lane, F_ANGLE_MEAS] = measured
    out[lane, F_P] = (S[X_P, lane] - patm) * 1e-3
    out[lane, F_P + 1] = (S[X_P + 1, lane] - patm) * 1e-3
    for m in range(2):
        x = x_lev if m == 0 else x_dep
        duty, exhaust, limit = _transform(
            S, blocks, lane, kind, settings, x, forced[m], forced[2 + m], m, k, n_sub, out
        )
        W[W_DUTY + m, lane] = duty
        W[W_EXHAUST + m, lane] = exhaust
        W[W_LIMIT + m, lane] = limit
        W[W_PULSE + m, lane] = 1.0 if (kind == KIND_PULSE and forced[m] < 0.0) else 0.0
        W[W_COMMANDED + m, lane] = 0.0
        W[W_OPEN_IN + m, lane] = 0.0
        W[W_OPEN_EX + m, lane] = 0.0
    supply = robot[R_PSUP]
    if noise:  # supply ripple, slow (< 1 Hz) next to the tick: evaluated once per tick
        t = k / settings[S_FS_TICK]
        supply += robot[R_RIPPLE] * math.sin(
            2.0 * math.pi * robot[R_RIPPLE_HZ] * t + S[X_PHASE, lane]
        )
    W[W_SUPPLY, lane] = supply
    return measured


@numba.njit(**INLINE)
def _valve(is_open, count, command, on_steps, off_steps):  # type: ignore[no-untyped-def]
    """On/off valve with pull-in and drop-out delays [substeps], branch-free.

    The valve takes the commanded state (0/1) once the command has differed from its state
    for ``on_steps`` (opening) or ``off_steps`` (closing) consecutive substeps.
    Returns the new count; the caller switches the valve when it reaches 0 from a switch."""
    count = (count + 1.0) * abs(command - is_open)
    need = on_steps * command + off_steps * (1.0 - command)
    return count if count < need else -1.0


@numba.njit(**INLINE)
def _flow(p_up, p_down, q, b, inv_span):  # type: ignore[no-untyped-def]
    """ISO 6358 mass flow [kg/s] from p_up to p_down (negative if reversed), branch-free;
    ``inv_span`` = 1 / (1 - b). Same law as :func:`myodrive.insect.physics.orifice_mass_flow`."""
    high = max(p_up, p_down)
    low = min(p_up, p_down)
    x = max((low / high - b) * inv_span, 0.0)
    flow = q * high * math.sqrt(max(1.0 - x * x, 0.0))
    return flow if p_up >= p_down else -flow


@numba.njit(**INLINE)
def _pressure(p, v_in, v_ex, eps, eps_rate, supply, c):  # type: ignore[no-untyped-def]
    """One BPA over one step: capacitance with rectified inflow,
    dp/dt = n (R T mdot - p dV/dt) / V; ``c`` the hoisted constants. Returns p [Pa abs]."""
    s = 1.0 - eps
    volume = c[0] * s * (1.0 - s * s * c[1]) + c[2]
    dvolume = c[0] * (3.0 * s * s * c[1] - 1.0) * eps_rate
    flow = v_in * _flow(supply, p, c[3], c[5], c[6]) - v_ex * _flow(p, c[8], c[4], c[5], c[6])
    p_new = p + c[7] * (c[9] * flow - p * dvolume) / volume
    # an open inlet cannot fill past its source, nor an open exhaust empty below atmosphere
    p_new = min(p_new, supply) if (v_in > 0.5 and p <= supply) else p_new
    p_new = max(p_new, c[8]) if (v_ex > 0.5 and p >= c[8]) else p_new
    # relief valve at the supply's maximum, anti-vacuum check valve at atmosphere
    return min(max(p_new, c[8]), c[10])


@numba.njit(**INLINE)
def _force(p, eps, c):  # type: ignore[no-untyped-def]
    """Tondu-Lopez force [N] of a BPA at absolute pressure p; never negative."""
    shortening = 1.0 - c[13] * eps
    force = c[11] * (p - c[8]) * (c[12] * shortening * shortening - c[14])
    return max(force, 0.0) if shortening > 0.0 else 0.0


@numba.njit(**NJIT)
def constants(robot, dt):  # type: ignore[no-untyped-def]
    """The per-step constants the physics loop reads, gathered in one small array."""
    c = np.zeros(24)
    c[0] = robot[R_V0] * robot[R_BT]
    c[1] = robot[R_COS2]
    c[2] = robot[R_VDEAD]
    c[3] = robot[R_QIN]
    c[4] = robot[R_QEX]
    c[5] = robot[R_B]
    c[6] = 1.0 / (1.0 - robot[R_B])
    c[7] = dt * robot[R_N]
    c[8] = robot[R_PATM]
    c[9] = robot[R_RT]
    c[10] = robot[R_PSUP] + robot[R_RIPPLE]
    c[11] = robot[R_AREA]
    c[12] = robot[R_A]
    c[13] = robot[R_K]
    c[14] = robot[R_BT]
    c[15] = robot[R_ARM]
    c[16] = 1.0 / robot[R_L0]
    c[17] = robot[R_EMIN]
    c[18] = robot[R_THMIN]
    c[19] = robot[R_THMAX]
    c[20] = robot[R_C]
    c[21] = robot[R_FRIC]
    c[22] = robot[R_FSMOOTH]
    c[23] = dt / robot[R_I]
    return c


@numba.njit(**INLINE)
def _substep(S, W, c, lanes, s, phase, period, dt, on_steps, off_steps):  # type: ignore[no-untyped-def]
    """One physics step of every lane: PWM and valves, both BPAs, joint mechanics.

    Straight-line, branch-free code over contiguous lanes with the constants hoisted, so
    the compiler can vectorise it across lanes."""
    v0 = c[0]
    cos2 = c[1]
    dead = c[2]
    qin = c[3]
    qex = c[4]
    b = c[5]
    span = c[6]
    ndt = c[7]
    patm = c[8]
    rt = c[9]
    pmax = c[10]
    area = c[11]
    a = c[12]
    k = c[13]
    bt = c[14]
    arm = c[15]
    inv_length = c[16]
    emin = c[17]
    thmin = c[18]
    thmax = c[19]
    damping = c[20]
    friction = c[21]
    smoothing = c[22]
    step = c[23]
    local = (v0, cos2, dead, qin, qex, b, span, ndt, patm, rt, pmax, area, a, k, bt)
    fphase = float(phase)
    fs = float(s)
    for lane in range(lanes):
        theta = S[X_TH, lane]
        omega = S[X_OM, lane]
        rate = arm * omega * inv_length
        # commands: PWM from the period start (inlet) and toward its end (exhaust), or pulse
        pulse_lev = 1.0 if (fs - S[X_ONSET, lane]) * dt < W[W_LIMIT, lane] else 0.0
        pwm_lev = 1.0 if fphase < W[W_DUTY, lane] * period else 0.0
        cmd_lev = pulse_lev if W[W_PULSE, lane] > 0.5 else pwm_lev
        ex_lev = 1.0 if fphase >= period - W[W_EXHAUST, lane] * period else 0.0
        pulse_dep = 1.0 if (fs - S[X_ONSET + 1, lane]) * dt < W[W_LIMIT + 1, lane] else 0.0
        pwm_dep = 1.0 if fphase < W[W_DUTY + 1, lane] * period else 0.0
        cmd_dep = pulse_dep if W[W_PULSE + 1, lane] > 0.5 else pwm_dep
        ex_dep = 1.0 if fphase >= period - W[W_EXHAUST + 1, lane] * period else 0.0
        W[W_COMMANDED, lane] += cmd_lev
        W[W_COMMANDED + 1, lane] += cmd_dep
        # valves
        count = _valve(S[X_INV, lane], S[X_INC, lane], cmd_lev, on_steps, off_steps)
        vin_lev = cmd_lev if count < 0.0 else S[X_INV, lane]
        S[X_INV, lane] = vin_lev
        S[X_INC, lane] = max(count, 0.0)
        count = _valve(S[X_EXV, lane], S[X_EXC, lane], ex_lev, on_steps, off_steps)
        vex_lev = ex_lev if count < 0.0 else S[X_EXV, lane]
        S[X_EXV, lane] = vex_lev
        S[X_EXC, lane] = max(count, 0.0)
        count = _valve(S[X_INV + 1, lane], S[X_INC + 1, lane], cmd_dep, on_steps, off_steps)
        vin_dep = cmd_dep if count < 0.0 else S[X_INV + 1, lane]
        S[X_INV + 1, lane] = vin_dep
        S[X_INC + 1, lane] = max(count, 0.0)
        count = _valve(S[X_EXV + 1, lane], S[X_EXC + 1, lane], ex_dep, on_steps, off_steps)
        vex_dep = ex_dep if count < 0.0 else S[X_EXV + 1, lane]
        S[X_EXV + 1, lane] = vex_dep
        S[X_EXC + 1, lane] = max(count, 0.0)
        W[W_OPEN_IN, lane] += vin_lev
        W[W_OPEN_EX, lane] += vex_lev
        W[W_OPEN_IN + 1, lane] += vin_dep
        W[W_OPEN_EX + 1, lane] += vex_dep
        # BPAs: the levator is longest at the upper stop, the depressor at the lower
        supply = W[W_SUPPLY, lane]
        eps_lev = emin + arm * (thmax - theta) * inv_length
        eps_dep = emin + arm * (theta - thmin) * inv_length
        p_lev = _pressure(S[X_P, lane], vin_lev, vex_lev, eps_lev, -rate, supply, local)
        p_dep = _pressure(S[X_P + 1, lane], vin_dep, vex_dep, eps_dep, rate, supply, local)
        S[X_P, lane] = p_lev
        S[X_P + 1, lane] = p_dep
        f_lev = _force(p_lev, eps_lev, local)
        f_dep = _force(p_dep, eps_dep, local)
        # joint: I dw/dt = r (F_dep - F_lev) - c w - smoothed Coulomb friction; rigid stops
        torque = arm * (f_dep - f_lev) - damping * omega
        torque -= friction * omega / (abs(omega) + smoothing)
        omega += step * torque
        theta += dt * omega
        omega = max(omega, 0.0) if theta <= thmin else omega
        omega = min(omega, 0.0) if theta >= thmax else omega
        S[X_TH, lane] = min(max(theta, thmin), thmax)
        S[X_OM, lane] = omega


@numba.njit(**NJIT)
def tick(S, W, blocks, kind, settings, robot, x_lev, x_dep, forced, k, seeds, noise, out, measured):  # type: ignore[no-untyped-def]
    """Advance every lane by control tick k.

    ``S`` (N_STATE, L) state, ``W`` (N_WORK, L) scratch, ``blocks`` (L, 2, 5) transform
    columns, ``x_lev`` / ``x_dep`` (L,) EMG samples [mV], ``forced`` (4,) inlet and exhaust
    duties overriding the transform (levator, depressor; < 0 = not forced), ``seeds`` (L,);
    fills ``out`` (L, N_FIELDS) and ``measured`` (L,) [deg].
    """
    lanes = S.shape[1]
    n_sub = int(robot[R_SUB])
    dt = 1.0 / (settings[S_FS_TICK] * n_sub)
    period = 10 * n_sub
    on_steps = robot[R_TON] / dt
    off_steps = robot[R_TOFF] / dt
    c = constants(robot, dt)
    for lane in range(lanes):
        measured[lane] = _begin_tick(
            S,
            W,
            blocks,
            lane,
            kind,
            settings,
            robot,
            x_lev[lane],
            x_dep[lane],
            forced,
            k,
            seeds[lane],
            noise,
            out,
        )
    first = k * n_sub
    phase0 = first % period
    for j in range(n_sub):
        _substep(S, W, c, lanes, first + j, phase0 + j, period, dt, on_steps, off_steps)
    for lane in range(lanes):
        for m in range(2):
            if W[W_COMMANDED + m, lane] > 0.0:
                S[X_LAST + m, lane] = k
            if kind == KIND_PULSE:
                out[lane, F_DUTY + m] = W[W_COMMANDED + m, lane] / n_sub
            else:
                out[lane, F_DUTY + m] = W[W_DUTY + m, lane]
            out[lane, F_COMMAND + m] = W[W_COMMANDED + m, lane] / n_sub
            out[lane, F_INLET + m] = W[W_OPEN_IN + m, lane] / n_sub
            out[lane, F_EXHAUST + m] = W[W_OPEN_EX + m, lane] / n_sub
        out[lane, F_SUPPLY] = (W[W_SUPPLY, lane] - robot[R_PATM]) * 1e-3


@numba.njit(**NJIT)
def new_lanes(robot, seeds, noise):  # type: ignore[no-untyped-def]
    """Fresh (state, scratch) arrays for len(seeds) lanes."""
    lanes = seeds.shape[0]
    S = np.zeros((N_STATE, lanes))
    for lane in range(lanes):
        S[:, lane] = initial_state(robot, seeds[lane], noise)
    return S, np.zeros((N_WORK, lanes))


@numba.njit(**NJIT)
def run_lanes(
    blocks, kind, settings, robot, emg, diag_in, diag_ex, reference, n_plays, seeds, noise, record
):  # type: ignore[no-untyped-def]
    """Diagnostic, then the data played ``n_plays`` times, for L parameter blocks at once.

    Returns (errors (L,) [deg^2], trajectories (L, ticks, N_FIELDS), or (L, 0, N_FIELDS)
    unless ``record``). The error sums (reference - measured angle)^2 over the last
    playing, the robot angle sampled once per PWM period at the reference's samples.
    """
    lanes = blocks.shape[0]
    S, W = new_lanes(robot, seeds, noise)
    n_diag = diag_in.shape[1]
    n_data = emg.shape[1]
    total = n_diag + n_plays * n_data
    trajectories = np.zeros((lanes, total if record else 0, N_FIELDS))
    out = np.zeros((lanes, N_FIELDS))
    measured = np.zeros(lanes)
    x_lev = np.zeros(lanes)
    x_dep = np.zeros(lanes)
    forced = np.full(4, -1.0)
    errors = np.zeros(lanes)
    last_play = n_diag + (n_plays - 1) * n_data
    for k in range(total):
        if k < n_diag:
            x_lev[:] = 0.0
            x_dep[:] = 0.0
            for i in range(2):
                forced[i] = diag_in[i, k]
                forced[2 + i] = diag_ex[i, k]
        else:
            d = (k - n_diag) % n_data
            x_lev[:] = emg[0, d]
            x_dep[:] = emg[1, d]
            forced[:] = -1.0
        tick(
            S,
            W,
            blocks,
            kind,
            settings,
            robot,
            x_lev,
            x_dep,
            forced,
            k,
            seeds,
            noise,
            out,
            measured,
        )
        if k >= last_play and (k - last_play) % 10 == 0:
            target = reference[(k - last_play) // 10]
            for lane in range(lanes):
                errors[lane] += (target - measured[lane]) ** 2
        if record:
            trajectories[:, k, :] = out
    return errors, trajectories


LANES = 8


@numba.njit(cache=True, parallel=True, error_model="numpy")
def simulate_batch(
    blocks, kind, settings, robot, emg, diag_in, diag_ex, reference, n_plays, seeds, noise
):  # type: ignore[no-untyped-def]
    """Errors [deg^2] of a batch of parameter blocks (B, 2, 5): groups of LANES lanes,
    the groups in parallel."""
    count = blocks.shape[0]
    groups = (count + LANES - 1) // LANES
    errors = np.zeros(count)
    for g in numba.prange(groups):
        start = g * LANES
        stop = min(start + LANES, count)
        group_errors, _ = run_lanes(
            blocks[start:stop],
            kind,
            settings,
            robot,
            emg,
            diag_in,
            diag_ex,
            reference,
            n_plays,
            seeds[start:stop],
            noise,
            False,
        )
        errors[start:stop] = group_errors
    return errors
