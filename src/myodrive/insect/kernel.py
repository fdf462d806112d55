"""The compiled simulation of the robot joint under a transform, one 559 Hz tick at a time.

:func:`tick` advances L independent lanes (parameter sets) by one control tick
(``substeps`` physics steps): sensors, transform, PWM and valves, BPA pressures and forces,
joint mechanics. The batch kernel :func:`simulate_batch` runs lanes of parameter sets and
the streaming runner (:mod:`myodrive.insect.stream`) one lane, both through :func:`tick`, so
they give the same trajectories. Constants arrive packed (:meth:`RobotParams.packed`,
indices ``R_*``); the state is an explicit flat array of ``N_STATE`` rows (``X_*``) of
``LANES`` lanes each, element ``row * LANES + lane``. The physics step is straight-line,
branch-free code over contiguous lanes whose rows lie ``LANES`` apart, which the compiler
vectorises (SIMD) across lanes.
"""

from __future__ import annotations

import numba
import numpy as np

from myodrive.insect.lane import _begin_tick, new_lanes
from myodrive.insect.layout import (
    F_COMMAND,
    F_DUTY,
    F_EXHAUST,
    F_INLET,
    F_SUPPLY,
    KIND_PULSE,
    LANES,
    N_FIELDS,
    R_PATM,
    R_SUB,
    R_TOFF,
    R_TON,
    S_FS_TICK,
    W_COMMANDED,
    W_DUTY,
    W_OPEN_EX,
    W_OPEN_IN,
    W_SUPPLY,
    X_LAST,
)
from myodrive.insect.step import _substep, constants


@numba.njit(cache=True, error_model="numpy", inline="always")
def _tick(
    S, W, c, blocks, kind, settings, robot, x_lev, x_dep, forced, k, seeds, noise, out, measured
):
    """Advance every lane by control tick k.

    ``S`` (N_STATE * LANES) state, ``W`` (N_WORK * LANES) scratch, ``c`` from
    :func:`constants`, ``blocks`` (n, 2, 5) transform columns of the n <= LANES lanes in
    use, ``x_lev`` / ``x_dep`` (n,) EMG samples [mV], ``forced`` (4,) inlet and exhaust duties
    overriding the transform (levator, depressor; < 0 = not forced), ``seeds`` (n,); fills
    ``out`` (n, N_FIELDS) and ``measured`` (n,) [deg].
    """
    lanes = blocks.shape[0]
    n_sub = int(robot[R_SUB])
    dt = 1.0 / (settings[S_FS_TICK] * n_sub)
    period = 10 * n_sub
    on_steps = robot[R_TON] / dt
    off_steps = robot[R_TOFF] / dt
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
        _substep(
            S,
            W,
            c,
            lanes,
            float(first + j),
            float(phase0 + j),
            float(period),
            dt,
            on_steps,
            off_steps,
        )
    for lane in range(lanes):
        for m in range(2):
            commanded = W[(W_COMMANDED + m) * LANES + lane]
            if commanded > 0.0:
                S[(X_LAST + m) * LANES + lane] = k
            out[lane, F_COMMAND + m] = commanded / n_sub
            if kind == KIND_PULSE:
                out[lane, F_DUTY + m] = commanded / n_sub
            else:
                out[lane, F_DUTY + m] = W[(W_DUTY + m) * LANES + lane]
            out[lane, F_INLET + m] = W[(W_OPEN_IN + m) * LANES + lane] / n_sub
            out[lane, F_EXHAUST + m] = W[(W_OPEN_EX + m) * LANES + lane] / n_sub
        out[lane, F_SUPPLY] = (W[W_SUPPLY * LANES + lane] - robot[R_PATM]) * 1e-3


def _specialise(kind: int, noise: bool):
    """Compile the runners for one transform kind and noise setting: both are compile-time
    constants inside, so the branches they select are folded away (measured: ~3x faster
    per tick than passing them as run-time arguments)."""

    @numba.njit(cache=True, error_model="numpy")
    def tick_one(S, W, c, blocks, settings, robot, x_lev, x_dep, forced, k, seeds, out, measured):
        _tick(
            S,
            W,
            c,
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

    @numba.njit(cache=True, error_model="numpy")
    def run(blocks, settings, robot, emg, diag_in, diag_ex, reference, n_plays, seeds, record):
        lanes = blocks.shape[0]
        S, W = new_lanes(robot, seeds, noise)
        n_sub = int(robot[R_SUB])
        c = constants(robot, 1.0 / (settings[S_FS_TICK] * n_sub))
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
        for k in range(n_diag):  # the diagnostic: duties forced, no EMG
            for i in range(2):
                forced[i] = diag_in[i, k]
                forced[2 + i] = diag_ex[i, k]
            _tick(
                S,
                W,
                c,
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
            if record:
                trajectories[:, k, :] = out
        forced[:] = -1.0
        k = n_diag
        for play in range(n_plays):  # the data, played n_plays times without a break
            scored = play == n_plays - 1
            for d in range(n_data):
                x_lev[:] = emg[0, d]
                x_dep[:] = emg[1, d]
                _tick(
                    S,
                    W,
                    c,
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
                if scored and d % 10 == 0:
                    target = reference[d // 10]
                    for lane in range(lanes):
                        errors[lane] += (target - measured[lane]) ** 2
                if record:
                    trajectories[:, k, :] = out
                k += 1
        return errors, trajectories

    @numba.njit(cache=True, parallel=True, error_model="numpy")
    def batch(blocks, settings, robot, emg, diag_in, diag_ex, reference, n_plays, seeds):
        count = blocks.shape[0]
        groups = (count + LANES - 1) // LANES
        errors = np.zeros(count)
        for g in numba.prange(groups):
            start = g * LANES
            stop = min(start + LANES, count)
            group_errors, _ = run(
                blocks[start:stop],
                settings,
                robot,
                emg,
                diag_in,
                diag_ex,
                reference,
                n_plays,
                seeds[start:stop],
                False,
            )
            errors[start:stop] = group_errors
        return errors

    return tick_one, run, batch


_KERNELS = {
    (kind, noise): _specialise(kind, noise) for kind in (0, 1, 2) for noise in (False, True)
}


def tick(
    S, W, c, blocks, kind, settings, robot, x_lev, x_dep, forced, k, seeds, noise, out, measured
):
    """:func:`_tick` for the streaming runner (one call per control tick)."""
    _KERNELS[(int(kind), bool(noise))][0](
        S, W, c, blocks, settings, robot, x_lev, x_dep, forced, k, seeds, out, measured
    )


def run_lanes(
    blocks, kind, settings, robot, emg, diag_in, diag_ex, reference, n_plays, seeds, noise, record
):
    """Diagnostic, then the data played ``n_plays`` times, for n <= LANES parameter blocks.

    Returns (errors (n,) [deg^2], trajectories (n, ticks, N_FIELDS), or (n, 0, N_FIELDS)
    unless ``record``). The error sums (reference - measured angle)^2 over the last
    playing, the robot angle sampled once per PWM period at the reference's samples.
    """
    if blocks.shape[0] > LANES:
        raise ValueError(f"at most {LANES} lanes per call, got {blocks.shape[0]}")
    return _KERNELS[(int(kind), bool(noise))][1](
        blocks, settings, robot, emg, diag_in, diag_ex, reference, n_plays, seeds, record
    )


def simulate_batch(
    blocks, kind, settings, robot, emg, diag_in, diag_ex, reference, n_plays, seeds, noise
):
    """Errors [deg^2] of a batch of parameter blocks (B, 2, 5): groups of LANES lanes,
    the groups in parallel over the cores."""
    return _KERNELS[(int(kind), bool(noise))][2](
        blocks, settings, robot, emg, diag_in, diag_ex, reference, n_plays, seeds
    )
