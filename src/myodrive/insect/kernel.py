"""The compiled simulation of the robot joint under a transform, one 559 Hz tick at a time.

:func:`tick` advances L independent lanes (parameter sets) by one control tick
(``substeps`` physics steps): sensors, transform, PWM and valves, BPA pressures and forces,
joint mechanics. The batch kernel :func:`simulate_batch` runs lanes of parameter sets and
the streaming runner (:mod:`myodrive.insect.stream`) one lane, both through :func:`tick`, so
they give the same trajectories. Constants arrive packed (:meth:`RobotParams.packed`,
indices ``R_*``); the state is an explicit flat array of ``N_STATE`` rows (``X_*``) of
``LANES`` lanes each, element ``row * LANES + lane``, and so are the scratch (``W_*``) and
the transform parameters (:func:`myodrive.insect.lane.pack_parameters`). Every part of a
tick is a loop over contiguous lanes whose rows lie ``LANES`` apart, mostly straight-line
and branch-free, which the compiler vectorises (SIMD) across lanes.
"""

from __future__ import annotations

import numba
import numpy as np

from myodrive.insect.lane import begin_tick, new_lanes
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
    S_PWM_STEPS,
    W_COMMAND_LENGTH,
    W_DUTY,
    W_SUPPLY,
    X_LAST,
)
from myodrive.insect.step import _substep, constants
from myodrive.insect.valves import open_time, plan_valves


@numba.njit(cache=True, error_model="numpy", inline="always")
def _tick(
    S, W, P, c, lanes, kind, settings, robot, x_lev, x_dep, forced, k, seeds, noise, out, measured
):
    """Advance the first ``lanes`` lanes by control tick k.

    ``S`` (N_STATE * LANES) state, ``W`` (N_WORK * LANES) scratch, ``P`` packed transform
    parameters, ``c`` from :func:`constants`, ``x_lev`` / ``x_dep`` the EMG samples [mV],
    ``forced`` (4,) inlet and exhaust duties overriding the transform (levator, depressor;
    < 0 = not forced), ``seeds`` noise seeds; fills ``out`` (N_FIELDS, lanes) and
    ``measured`` (lanes,) [deg].
    """
    n_sub = int(robot[R_SUB])
    dt = 1.0 / (settings[S_FS_TICK] * n_sub)
    period_steps = int(settings[S_PWM_STEPS])  # the PWM period (RobotParams.schedule)
    first = k * n_sub
    begin_tick(
        S, W, P, lanes, kind, settings, robot, x_lev, x_dep, forced, k, seeds, noise, out, measured
    )
    plan_valves(
        S,
        W,
        lanes,
        float(first),
        float(first % period_steps),
        float(period_steps),
        n_sub,
        1.0 / dt,
        robot[R_TON] / dt,
        robot[R_TOFF] / dt,
    )
    for j in range(n_sub):
        _substep(S, W, c, lanes, j, dt)
    for m in range(2):
        for lane in range(lanes):
            commanded = W[(W_COMMAND_LENGTH + m) * LANES + lane] / n_sub
            if commanded > 0.0:
                S[(X_LAST + m) * LANES + lane] = k
            out[F_COMMAND + m, lane] = commanded
            duty = commanded if kind == KIND_PULSE else W[(W_DUTY + m) * LANES + lane]
            out[F_DUTY + m, lane] = duty
            out[F_INLET + m, lane] = open_time(W, lane, m, n_sub)
            out[F_EXHAUST + m, lane] = open_time(W, lane, 2 + m, n_sub)
    for lane in range(lanes):
        out[F_SUPPLY, lane] = (W[W_SUPPLY * LANES + lane] - robot[R_PATM]) * 1e-3


@numba.njit(cache=True, error_model="numpy", inline="always")
def _evaluate(
    S, W, P, c, lanes, kind, settings, robot, emg, diag, reference, n_plays, seeds, noise, record
):
    """The diagnostic (``diag`` (4, ticks): forced inlet then exhaust duties), then the data
    played ``n_plays`` times without a break. Returns (errors (lanes,) of the last playing,
    trajectories (lanes, ticks, N_FIELDS), or (lanes, 0, N_FIELDS) unless ``record``)."""
    n_diag = diag.shape[1]
    n_data = emg.shape[1]
    total = n_diag + n_plays * n_data
    trajectories = np.zeros((lanes, total if record else 0, N_FIELDS))
    out = np.zeros((N_FIELDS, lanes))
    measured = np.zeros(lanes)
    forced = np.full(4, -1.0)
    errors = np.zeros(lanes)
    for k in range(total):
        d = (k - n_diag) % n_data
        x_lev = x_dep = 0.0
        if k < n_diag:  # the diagnostic: duties forced, no EMG
            forced[:] = diag[:, k]
        else:
            forced[:] = -1.0
            x_lev = emg[0, d]
            x_dep = emg[1, d]
        _tick(
            S,
            W,
            P,
            c,
            lanes,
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
        if k >= total - n_data and d % 10 == 0:  # scored: the last playing
            target = reference[d // 10]
            for lane in range(lanes):
                errors[lane] += (target - measured[lane]) ** 2
        if record:
            for field in range(N_FIELDS):
                for lane in range(lanes):
                    trajectories[lane, k, field] = out[field, lane]
    return errors, trajectories


def _specialise(kind: int, noise: bool):
    """Compile the runners for one transform kind and noise setting: both are compile-time
    constants inside, so the branches they select are folded away (measured: ~3x faster
    per tick than passing them as run-time arguments)."""

    @numba.njit(cache=True, error_model="numpy")
    def tick_one(S, W, P, c, settings, robot, x_lev, x_dep, forced, k, seeds, out, measured):
        _tick(
            S,
            W,
            P,
            c,
            seeds.shape[0],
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
    def run(blocks, settings, robot, emg, diag, reference, n_plays, seeds, record):
        S, W, P = new_lanes(robot, blocks, seeds, noise)
        c = constants(robot, 1.0 / (settings[S_FS_TICK] * robot[R_SUB]))
        lanes = blocks.shape[0]
        if lanes == 1:  # one lane as a constant: its loops compile away
            return _evaluate(
                S,
                W,
                P,
                c,
                1,
                kind,
                settings,
                robot,
                emg,
                diag,
                reference,
                n_plays,
                seeds,
                noise,
                record,
            )
        return _evaluate(
            S,
            W,
            P,
            c,
            lanes,
            kind,
            settings,
            robot,
            emg,
            diag,
            reference,
            n_plays,
            seeds,
            noise,
            record,
        )

    @numba.njit(cache=True, parallel=True, error_model="numpy")
    def batch(blocks, settings, robot, emg, diag, reference, n_plays, seeds, record):
        # ``record`` (False) and contiguous groups make these calls of ``run`` share its
        # compile with the trajectory runs' (a literal False or a sliced view would not)
        count = blocks.shape[0]
        groups = (count + LANES - 1) // LANES
        errors = np.zeros(count)
        for g in numba.prange(groups):
            start = g * LANES
            stop = min(start + LANES, count)
            group_errors, _ = run(
                np.ascontiguousarray(blocks[start:stop]),
                settings,
                robot,
                emg,
                diag,
                reference,
                n_plays,
                np.ascontiguousarray(seeds[start:stop]),
                record,
            )
            errors[start:stop] = group_errors
        return errors

    return tick_one, run, batch


_KERNELS = {
    (kind, noise): _specialise(kind, noise) for kind in (0, 1, 2) for noise in (False, True)
}


def tick(S, W, P, c, kind, settings, robot, x_lev, x_dep, forced, k, seeds, noise, out, measured):
    """:func:`_tick` for the streaming runner (one call per control tick)."""
    _KERNELS[(int(kind), bool(noise))][0](
        S, W, P, c, settings, robot, x_lev, x_dep, forced, k, seeds, out, measured
    )


def run_lanes(blocks, kind, settings, robot, emg, diag, reference, n_plays, seeds, noise, record):
    """Diagnostic (``diag`` (4, ticks): forced inlet duties of levator and depressor, then
    exhaust duties), then the data played ``n_plays`` times, for n <= LANES parameter blocks.

    Returns (errors (n,) [deg^2], trajectories (n, ticks, N_FIELDS), or (n, 0, N_FIELDS)
    unless ``record``). The error sums (reference - measured angle)^2 over the last
    playing, the robot angle sampled once per PWM period at the reference's samples.
    """
    if blocks.shape[0] > LANES:
        raise ValueError(f"at most {LANES} lanes per call, got {blocks.shape[0]}")
    return _KERNELS[(int(kind), bool(noise))][1](
        blocks, settings, robot, emg, diag, reference, n_plays, seeds, record
    )


def simulate_batch(blocks, kind, settings, robot, emg, diag, reference, n_plays, seeds, noise):
    """Errors [deg^2] of a batch of parameter blocks (B, 2, 5): groups of LANES lanes,
    the groups in parallel over the cores."""
    return _KERNELS[(int(kind), bool(noise))][2](
        blocks, settings, robot, emg, diag, reference, n_plays, seeds, False
    )
