"""The inlet and exhaust valves over one control tick, in exact continuous time, compiled.

Within a tick every valve's command has at most one edge: the inlet is on from the tick's
start up to the PWM edge (duty x period into the period) or the pulse's end, the exhaust
off up to its PWM edge (toward the period's end) and on after it. A valve takes the
commanded state once the command has differed from its state for its pull-in (opening) or
drop-out (closing) delay without a break. So each valve's state over a tick is its state at
the start toggled at no more than two instants, which :func:`plan_valves` finds once per
tick and :func:`open_fraction` integrates over each physics step: the valves' edges are
exact whatever the physics step. Times inside a tick are in physics steps, whole numbers at
step boundaries, so an edge on a boundary is exact too.
"""

from __future__ import annotations

import numba

from myodrive.insect.layout import (
    LANES,
    W_COMMAND_END,
    W_COMMAND_LENGTH,
    W_COMMAND_START,
    W_DUTY,
    W_EXHAUST,
    W_LIMIT,
    W_PULSE,
    W_START_OPEN,
    W_TOGGLE1,
    W_TOGGLE2,
    X_ONSET,
    X_VALVE,
    X_WAITED,
)


@numba.njit(cache=True, error_model="numpy")
def _segment(is_open, waited, command, start, length, open_delay, close_delay):
    """A delayed valve under a constant ``command`` (0/1) from ``start`` for ``length``.

    ``waited`` is how long the command has differed from the valve's state so far; all
    times in one unit. Returns (open at the end, waited at the end, switched 0/1, the
    instant of the switch)."""
    differ = abs(command - is_open)
    wait = max(open_delay * command + close_delay * (1.0 - command) - waited, 0.0)
    switch = differ * (length >= wait)
    waited = differ * (1.0 - switch) * (waited + length)
    return is_open + switch * (command - is_open), waited, switch, start + wait


@numba.njit(cache=True, error_model="numpy")
def plan_valve(is_open, waited, first, first_length, second, length, open_delay, close_delay):
    """One valve over a tick of ``length`` whose command is ``first`` for ``first_length``,
    then ``second``.

    Returns (open at the end, waited at the end, open at the start, first toggle, second
    toggle); a toggle that does not happen lies at ``length``. A zero-length
    part must carry its neighbour's command, so that it changes nothing.
    """
    start_open = is_open
    is_open, waited, switch1, at1 = _segment(
        is_open, waited, first, 0.0, first_length, open_delay, close_delay
    )
    is_open, waited, switch2, at2 = _segment(
        is_open, waited, second, first_length, length - first_length, open_delay, close_delay
    )
    toggle1 = switch1 * at1 + (1.0 - switch1) * (switch2 * at2 + (1.0 - switch2) * length)
    toggle2 = switch1 * switch2 * at2 + (1.0 - switch1 * switch2) * length
    return is_open, waited, start_open, toggle1, toggle2


@numba.njit(cache=True, error_model="numpy")
def open_fraction(start_open, toggle1, toggle2, j):
    """Fraction of physics step j of the tick (from j to j + 1) that a valve is open."""
    toggled = max(min(j + 1.0, toggle2) - max(j, toggle1), 0.0)
    return start_open + (1.0 - 2.0 * start_open) * toggled


@numba.njit(cache=True, error_model="numpy", inline="always")
def _inlet_commands(S, W, lanes, m, first_step, phase, period, ticks, rate):
    """Muscle m's inlet command over the tick: on from the tick's start up to the PWM edge
    (duty x period into the period) or the pulse's end."""
    L = LANES
    for lane in range(lanes):
        pwm_on = W[(W_DUTY + m) * L + lane] * period - phase
        pulse_on = S[(X_ONSET + m) * L + lane] + W[(W_LIMIT + m) * L + lane] * rate - first_step
        by_pulse = (W[(W_PULSE + m) * L + lane] > 0.5) * 1.0
        on = min(max(pwm_on + by_pulse * (pulse_on - pwm_on), 0.0), ticks)
        W[(W_COMMAND_START + m) * L + lane] = 1.0 * (on > 0.0)
        W[(W_COMMAND_LENGTH + m) * L + lane] = on
        W[(W_COMMAND_END + m) * L + lane] = 1.0 * (on >= ticks)


@numba.njit(cache=True, error_model="numpy", inline="always")
def _exhaust_commands(W, lanes, m, phase, period, ticks):
    """Muscle m's exhaust command over the tick: off up to the PWM edge, (1 - exhaust duty)
    x period into the period, then on."""
    L = LANES
    valve = 2 + m
    for lane in range(lanes):
        off = min(max(period - W[(W_EXHAUST + m) * L + lane] * period - phase, 0.0), ticks)
        W[(W_COMMAND_START + valve) * L + lane] = 1.0 - (off > 0.0)
        W[(W_COMMAND_LENGTH + valve) * L + lane] = off
        W[(W_COMMAND_END + valve) * L + lane] = 1.0 * (off < ticks)


@numba.njit(cache=True, error_model="numpy", inline="always")
def _plan_valve_lanes(S, W, lanes, valve, ticks, open_delay, close_delay):
    """Plan one valve of every lane from its command over the tick."""
    L = LANES
    for lane in range(lanes):
        plan = plan_valve(
            S[(X_VALVE + valve) * L + lane],
            S[(X_WAITED + valve) * L + lane],
            W[(W_COMMAND_START + valve) * L + lane],
            W[(W_COMMAND_LENGTH + valve) * L + lane],
            W[(W_COMMAND_END + valve) * L + lane],
            ticks,
            open_delay,
            close_delay,
        )
        S[(X_VALVE + valve) * L + lane] = plan[0]
        S[(X_WAITED + valve) * L + lane] = plan[1]
        W[(W_START_OPEN + valve) * L + lane] = plan[2]
        W[(W_TOGGLE1 + valve) * L + lane] = plan[3]
        W[(W_TOGGLE2 + valve) * L + lane] = plan[4]


@numba.njit(cache=True, error_model="numpy", inline="always")
def plan_valves(S, W, lanes, first_step, phase, period, n_sub, rate, open_delay, close_delay):
    """Plan the four valves of the first ``lanes`` lanes for the tick starting at physics
    step ``first_step``, ``phase`` steps into the PWM ``period`` [steps], ``rate`` physics
    steps per second; delays in steps.

    Reads the duties, pulse lengths [s] and pulse onsets [steps] the transform set; writes
    each valve's command over the tick, its start state and toggles, and its state at the
    tick's end. Each loop over lanes is short, branch-free and has constant rows, so that
    the compiler vectorises it (measured: a loop over valves or muscles inside stops it)."""
    ticks = float(n_sub)
    _inlet_commands(S, W, lanes, 0, first_step, phase, period, ticks, rate)
    _inlet_commands(S, W, lanes, 1, first_step, phase, period, ticks, rate)
    _exhaust_commands(W, lanes, 0, phase, period, ticks)
    _exhaust_commands(W, lanes, 1, phase, period, ticks)
    _plan_valve_lanes(S, W, lanes, 0, ticks, open_delay, close_delay)
    _plan_valve_lanes(S, W, lanes, 1, ticks, open_delay, close_delay)
    _plan_valve_lanes(S, W, lanes, 2, ticks, open_delay, close_delay)
    _plan_valve_lanes(S, W, lanes, 3, ticks, open_delay, close_delay)


@numba.njit(cache=True, error_model="numpy")
def open_time(W, lane, valve, ticks):
    """Fraction of the tick a valve is open, from its plan."""
    start_open = W[(W_START_OPEN + valve) * LANES + lane]
    toggled = W[(W_TOGGLE2 + valve) * LANES + lane] - W[(W_TOGGLE1 + valve) * LANES + lane]
    return start_open + (1.0 - 2.0 * start_open) * toggled / ticks
