"""Per-lane work of a control tick, compiled: the start state of an evaluation, the
sensors, and the transform that turns an EMG sample into inlet and exhaust duties.

Each part of :func:`begin_tick` is a loop over lanes with the lane-invariant choices
(transform kind, noise, forced duties) made outside it and rows LANES apart, so that the
compiler vectorises it; only the pulse-per-spike detector, a state machine, runs lane by
lane. Transform parameters arrive packed the same way (:func:`pack_parameters`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from myodrive.adc import quantise
from myodrive.insect.layout import (
    F_ANGLE,
    F_ANGLE_MEAS,
    F_P,
    F_PIN,
    KIND_PULSE,
    LANES,
    N_STATE,
    N_WORK,
    NO_ONSET,
    R_ANOISE,
    R_ASTEP,
    R_PATM,
    R_PNOISE,
    R_PSTEP,
    R_PSUP,
    R_RIPPLE,
    R_RIPPLE_HZ,
    R_SUB,
    R_TH0,
    R_TH0SD,
    R_THMAX,
    R_THMIN,
    S_FS_TICK,
    S_HOLD_TICKS,
    S_PULSE_MAX_S,
    S_RELEASE,
    S_THR_DEP,
    S_THR_LEV,
    W_DUTY,
    W_EXHAUST,
    W_LIMIT,
    W_PULSE,
    W_SUPPLY,
    X_AREA,
    X_LAST,
    X_ONSET,
    X_P,
    X_PHASE,
    X_PM,
    X_SPK,
    X_TH,
)
from myodrive.insect.physics import bell, gaussian
from myodrive.insect.transform import (
    COL_CONTROLLER_GAIN,
    COL_INPUT_GAIN,
    COL_LEAK_HOLD,
    COL_LEAK_RELEASE,
    COL_PULSE_GAIN,
    N_COLUMNS,
)


@numba.njit(cache=True, error_model="numpy")
def initial_state(robot: np.ndarray, seed: np.uint64, noise: bool) -> np.ndarray:
    """One lane's state (N_STATE,) at the start of an evaluation: at rest, both BPAs at
    atmospheric pressure, the start angle spread by noise, the supply ripple's phase drawn
    (kept as its sine and cosine)."""
    state = np.zeros(N_STATE)
    spread = robot[R_TH0SD] * gaussian(seed, 0, 7) if noise else 0.0
    state[X_TH] = min(max(robot[R_TH0] + spread, robot[R_THMIN]), robot[R_THMAX])
    state[X_P] = robot[R_PATM]
    state[X_P + 1] = robot[R_PATM]
    state[X_ONSET] = NO_ONSET
    state[X_ONSET + 1] = NO_ONSET
    state[X_LAST] = -1.0e9
    state[X_LAST + 1] = -1.0e9
    phase = 2.0 * math.pi * (0.5 + 0.5 * math.erf(gaussian(seed, 0, 6))) if noise else 0.0
    state[X_PHASE] = math.sin(phase)
    state[X_PHASE + 1] = math.cos(phase)
    return state


@numba.njit(cache=True, error_model="numpy")
def _row(m, column):
    """Row of muscle m's transform ``column`` in the packed parameters."""
    return (m * N_COLUMNS + column) * LANES


@numba.njit(cache=True, error_model="numpy", inline="always")
def _sensors(S, robot, lanes, k, seeds, noise, out, measured):
    """Pressure and angle sensors of every lane at tick k: noise, then the ADC's steps."""
    L = LANES
    patm = robot[R_PATM]
    for lane in range(lanes):
        n0 = n1 = n2 = 0.0
        if noise:
            n0 = bell(seeds[lane], k, 0)
            n1 = bell(seeds[lane], k, 1)
            n2 = bell(seeds[lane], k, 2)
        gauge_lev = (S[X_P * L + lane] - patm) * 1e-3
        gauge_dep = (S[(X_P + 1) * L + lane] - patm) * 1e-3
        S[X_PM * L + lane] = quantise(gauge_lev + robot[R_PNOISE] * n0, robot[R_PSTEP], 0.0, 1e3)
        S[(X_PM + 1) * L + lane] = quantise(
            gauge_dep + robot[R_PNOISE] * n1, robot[R_PSTEP], 0.0, 1e3
        )
        angle = math.degrees(S[X_TH * L + lane])
        measured[lane] = quantise(angle + robot[R_ANOISE] * n2, robot[R_ASTEP], -180.0, 360.0)
        out[F_ANGLE, lane] = angle
        out[F_ANGLE_MEAS, lane] = measured[lane]
        out[F_P, lane] = gauge_lev
        out[F_P + 1, lane] = gauge_dep


@numba.njit(cache=True, error_model="numpy", inline="always")
def _spikes(S, W, P, lanes, m, settings, x, k, n_sub, out):
    """Pulse-per-spike for muscle m: threshold detection of the EMG sample ``x`` [mV] with
    hysteresis (released below a fraction of the threshold); the pulse runs from the spike's
    onset [physics steps] for pulse gain x the spike's area so far [s], at most the
    longest pulse."""
    L = LANES
    fs_tick = settings[S_FS_TICK]
    threshold = settings[S_THR_LEV] if m == 0 else settings[S_THR_DEP]
    value = abs(x)
    for lane in range(lanes):
        spk = (X_SPK + m) * L + lane
        area = (X_AREA + m) * L + lane
        if S[spk] < 0.5:
            if value >= threshold:
                S[spk] = 1.0
                S[(X_ONSET + m) * L + lane] = k * n_sub
                S[area] = value / fs_tick
        elif value >= settings[S_RELEASE] * threshold:
            S[area] += value / fs_tick
        else:
            S[spk] = 0.0
        out[F_PIN + m, lane] = S[area] if S[spk] > 0.5 else 0.0
        pulse = P[_row(m, COL_PULSE_GAIN) + lane] * S[area]
        W[(W_LIMIT + m) * L + lane] = min(pulse, settings[S_PULSE_MAX_S])
        W[(W_DUTY + m) * L + lane] = 0.0


@numba.njit(cache=True, error_model="numpy", inline="always")
def _controller(S, W, P, lanes, m, x, forced, out):
    """Input pressure K_in x [kPa] of muscle m and the one-way pressure controller's inlet
    duty clip(K_c (K_in x - p_measured), 0, 1), or the ``forced`` duty if it is >= 0."""
    L = LANES
    for lane in range(lanes):
        p_in = P[_row(m, COL_INPUT_GAIN) + lane] * x
        out[F_PIN + m, lane] = p_in
        error = p_in - S[(X_PM + m) * L + lane]
        duty = min(max(P[_row(m, COL_CONTROLLER_GAIN) + lane] * error, 0.0), 1.0)
        W[(W_DUTY + m) * L + lane] = forced if forced >= 0.0 else duty
        W[(W_LIMIT + m) * L + lane] = 0.0


@numba.njit(cache=True, error_model="numpy", inline="always")
def _exhaust_duty(S, W, P, lanes, m, settings, k, forced):
    """Exhaust duty of muscle m: the hold leak while it was commanded within the hold time,
    else the release leak (equal for the constant-leak transforms); ``forced`` if >= 0."""
    L = LANES
    hold = settings[S_HOLD_TICKS]
    for lane in range(lanes):
        active = ((k - S[(X_LAST + m) * L + lane]) <= hold) * 1.0
        release = P[_row(m, COL_LEAK_RELEASE) + lane]
        leak = release + active * (P[_row(m, COL_LEAK_HOLD) + lane] - release)
        W[(W_EXHAUST + m) * L + lane] = forced if forced >= 0.0 else leak


@numba.njit(cache=True, error_model="numpy", inline="always")
def _transform(S, W, P, lanes, m, kind, settings, x, forced, k, n_sub, out):
    """Muscle m's transform for tick k: inlet duty or pulse, and exhaust duty."""
    by_pulse = kind == KIND_PULSE and forced[m] < 0.0
    if by_pulse:
        _spikes(S, W, P, lanes, m, settings, x, k, n_sub, out)
    else:
        _controller(S, W, P, lanes, m, x, forced[m], out)
    pulse_row = (W_PULSE + m) * LANES
    W[pulse_row : pulse_row + lanes] = 1.0 if by_pulse else 0.0
    _exhaust_duty(S, W, P, lanes, m, settings, k, forced[2 + m])


@numba.njit(cache=True, error_model="numpy", inline="always")
def _supply(S, W, robot, lanes, k, settings, noise):
    """Supply pressure [Pa abs] of every lane; with noise its slow ripple,
    sin(2 pi f t + phase) expanded so that one sine and cosine serve all lanes."""
    L = LANES
    if noise:
        angle = 2.0 * math.pi * robot[R_RIPPLE_HZ] * k / settings[S_FS_TICK]
        sin_a = robot[R_RIPPLE] * math.sin(angle)
        cos_a = robot[R_RIPPLE] * math.cos(angle)
        for lane in range(lanes):
            ripple = sin_a * S[(X_PHASE + 1) * L + lane] + cos_a * S[X_PHASE * L + lane]
            W[W_SUPPLY * L + lane] = robot[R_PSUP] + ripple
    else:
        W[W_SUPPLY * L : W_SUPPLY * L + lanes] = robot[R_PSUP]


@numba.njit(cache=True, error_model="numpy", inline="always")
def begin_tick(
    S, W, P, lanes, kind, settings, robot, x_lev, x_dep, forced, k, seeds, noise, out, measured
):
    """Sensors and transform of the first ``lanes`` lanes at the start of tick k.

    ``x_lev``, ``x_dep`` the EMG samples [mV] (the same for every lane), ``forced`` (4,)
    inlet and exhaust duties overriding the transform (< 0 = not forced); fills the
    sensor and input-pressure fields of ``out`` (N_FIELDS, lanes) and ``measured``
    (lanes,) [deg]."""
    n_sub = int(robot[R_SUB])
    _sensors(S, robot, lanes, k, seeds, noise, out, measured)
    _transform(S, W, P, lanes, 0, kind, settings, x_lev, forced, k, n_sub, out)
    _transform(S, W, P, lanes, 1, kind, settings, x_dep, forced, k, n_sub, out)
    _supply(S, W, robot, lanes, k, settings, noise)


@numba.njit(cache=True, error_model="numpy")
def pack_parameters(blocks):
    """Transform columns (n, 2, N_COLUMNS) for n <= LANES lanes as flat rows of LANES
    lanes, row ``m * N_COLUMNS + column``; unused lanes copy the last one."""
    n = blocks.shape[0]
    P = np.zeros(2 * N_COLUMNS * LANES)
    for lane in range(LANES):
        source = min(lane, n - 1)
        for m in range(2):
            for column in range(N_COLUMNS):
                P[_row(m, column) + lane] = blocks[source, m, column]
    return P


@numba.njit(cache=True, error_model="numpy")
def new_lanes(robot, blocks, seeds, noise):
    """Fresh flat (state, scratch, parameters) arrays for len(seeds) <= LANES lanes; unused
    lanes are copies of the last one, so every lane holds valid numbers."""
    S = np.zeros(N_STATE * LANES)
    for lane in range(LANES):
        column = initial_state(robot, seeds[min(lane, seeds.shape[0] - 1)], noise)
        for row in range(N_STATE):
            S[row * LANES + lane] = column[row]
    W = np.zeros(N_WORK * LANES)
    for lane in range(LANES):
        W[W_SUPPLY * LANES + lane] = robot[R_PSUP]
    return S, W, pack_parameters(blocks)
