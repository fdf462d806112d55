"""Per-lane work of a control tick, compiled: the start state of an evaluation, the
sensors, and the transform that turns an EMG sample into inlet and exhaust duties."""

from __future__ import annotations

import math

import numba
import numpy as np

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
    W_COMMANDED,
    W_DUTY,
    W_EXHAUST,
    W_LIMIT,
    W_OPEN_EX,
    W_OPEN_IN,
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
from myodrive.insect.physics import bell, gaussian, quantise
from myodrive.insect.transform import (
    COL_CONTROLLER_GAIN,
    COL_INPUT_GAIN,
    COL_LEAK_HOLD,
    COL_LEAK_RELEASE,
    COL_PULSE_GAIN,
)


@numba.njit(cache=True, error_model="numpy")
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


@numba.njit(cache=True, error_model="numpy", inline="always")
def _transform(S, blocks, lane, kind, settings, x, forced_in, forced_ex, m, k, n_sub, out):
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
    spk = (X_SPK + m) * LANES + lane
    area = (X_AREA + m) * LANES + lane
    if kind == KIND_PULSE and forced_in < 0.0:
        threshold = settings[S_THR_LEV] if m == 0 else settings[S_THR_DEP]
        value = abs(x)
        if S[spk] < 0.5:
            if value >= threshold:
                S[spk] = 1.0
                S[(X_ONSET + m) * LANES + lane] = k * n_sub
                S[area] = value / fs_tick
        elif value >= settings[S_RELEASE] * threshold:
            S[area] += value / fs_tick
        else:
            S[spk] = 0.0
        out[lane, F_PIN + m] = S[area] if S[spk] > 0.5 else 0.0
        limit = min(blocks[lane, m, COL_PULSE_GAIN] * S[area], settings[S_PULSE_MAX_S])
    elif forced_in >= 0.0:
        duty = forced_in
    else:
        error = p_in - S[(X_PM + m) * LANES + lane]
        duty = min(max(blocks[lane, m, COL_CONTROLLER_GAIN] * error, 0.0), 1.0)
    active = (k - S[(X_LAST + m) * LANES + lane]) <= settings[S_HOLD_TICKS]
    leak = blocks[lane, m, COL_LEAK_HOLD] if active else blocks[lane, m, COL_LEAK_RELEASE]
    exhaust = forced_ex if forced_ex >= 0.0 else leak
    return duty, exhaust, limit


@numba.njit(cache=True, error_model="numpy", inline="always")
def _begin_tick(
    S, W, blocks, lane, kind, settings, robot, x_lev, x_dep, forced, k, seed, noise, out
):
    """Sensors and transform of one lane at the start of tick k; returns the measured angle."""
    n_sub = int(robot[R_SUB])
    patm = robot[R_PATM]
    n0 = n1 = n2 = 0.0
    if noise:
        n0 = bell(seed, k, 0)
        n1 = bell(seed, k, 1)
        n2 = bell(seed, k, 2)
    p_lev = S[X_P * LANES + lane]
    p_dep = S[(X_P + 1) * LANES + lane]
    S[X_PM * LANES + lane] = quantise(
        (p_lev - patm) * 1e-3 + robot[R_PNOISE] * n0, robot[R_PSTEP], 0.0, 1000.0
    )
    S[(X_PM + 1) * LANES + lane] = quantise(
        (p_dep - patm) * 1e-3 + robot[R_PNOISE] * n1, robot[R_PSTEP], 0.0, 1000.0
    )
    angle = math.degrees(S[X_TH * LANES + lane])
    measured = quantise(angle + robot[R_ANOISE] * n2, robot[R_ASTEP], -180.0, 360.0)
    out[lane, F_ANGLE] = angle
    out[lane, F_ANGLE_MEAS] = measured
    out[lane, F_P] = (p_lev - patm) * 1e-3
    out[lane, F_P + 1] = (p_dep - patm) * 1e-3
    for m in range(2):
        x = x_lev if m == 0 else x_dep
        duty, exhaust, limit = _transform(
            S, blocks, lane, kind, settings, x, forced[m], forced[2 + m], m, k, n_sub, out
        )
        W[(W_DUTY + m) * LANES + lane] = duty
        W[(W_EXHAUST + m) * LANES + lane] = exhaust
        W[(W_LIMIT + m) * LANES + lane] = limit
        W[(W_PULSE + m) * LANES + lane] = 1.0 if (kind == KIND_PULSE and forced[m] < 0.0) else 0.0
        W[(W_COMMANDED + m) * LANES + lane] = 0.0
        W[(W_OPEN_IN + m) * LANES + lane] = 0.0
        W[(W_OPEN_EX + m) * LANES + lane] = 0.0
    supply = robot[R_PSUP]
    if noise:  # supply ripple, slow (< 1 Hz) next to the tick: evaluated once per tick
        t = k / settings[S_FS_TICK]
        supply += robot[R_RIPPLE] * math.sin(
            2.0 * math.pi * robot[R_RIPPLE_HZ] * t + S[X_PHASE * LANES + lane]
        )
    W[W_SUPPLY * LANES + lane] = supply
    return measured


@numba.njit(cache=True, error_model="numpy")
def new_lanes(robot, seeds, noise):
    """Fresh flat (state, scratch) arrays for len(seeds) <= LANES lanes; unused lanes are
    copies of the last one, so every lane holds valid numbers."""
    S = np.zeros(N_STATE * LANES)
    for lane in range(LANES):
        column = initial_state(robot, seeds[min(lane, seeds.shape[0] - 1)], noise)
        for row in range(N_STATE):
            S[row * LANES + lane] = column[row]
    W = np.zeros(N_WORK * LANES)
    for lane in range(LANES):
        W[W_SUPPLY * LANES + lane] = robot[R_PSUP]
    return S, W
