"""The orthosis's safety layer: sensor checks, the fault log, and a safe state that frees
the leg.

Detection: a load cell or Hall reading that is NaN, or whose update counter has not moved
for ``stale_s``, fails its check; every onset (a passing sensor failing) is logged with
its time, sensor and kind. A sensor that has failed is not trusted again in the run.

The safe state is transparent, not rigid: the first fault latches it, and the controller
(DFC or DHBM) is replaced by a ramp that leads the actuator's force from its value at the
fault to zero over ``fault_ramp_s`` [s], then releases the clutch. The ramp is closed on
the sensors still valid, with the actuator's speed fed the estimated rate of the
attachment length L, so that the drive follows the leg:

- load cell failed: the force is inferred from the Hall angle and the motor encoder
  through the attachment geometry and the strap stiffness k, F = k (L(theta) - x);
- Hall sensor failed: the load cell closes the loop, and the length comes from the
  encoder and the force, L = x + F / k;
- both failed: nothing closes a loop, the clutch is released at once.

The clutch is electromagnetic and normally open (released without current, so also on a
loss of power): released, the drive is decoupled and only the free rod's drag
``clutch_drag_n`` [N] reaches the cuffs, so the interaction torque is at most the drag
times the moment arm (1 N m for 5 N at 0.2 m) from detection + ``fault_ramp_s`` on, and
the wearer moves freely (the wearer's own EMG-driven torque then moves the knee as it does
unsupported). The motor is stopped; the state holds until the run ends (a reset).

Units: forces [N], lengths [m], speeds [m/s], times [s], angles [deg] as the Hall sensor
reads them.
"""

from __future__ import annotations

import math

import numba

from myodrive.exo.laws import moment_arm, mount_length
from myodrive.exo.layout import (
    P_KS,
    P_LOOP,
    P_RAMP,
    P_SPEED_FILTER,
    X_EVENTS,
    X_F_AT_FAULT,
    X_F_BAD,
    X_F_LAST,
    X_F_OK_PREV,
    X_FAULT,
    X_FAULT_T,
    X_L_PREV,
    X_LDOT,
    X_RELEASED,
    X_SPEED,
    X_TH_BAD,
    X_TH_LAST,
    X_TH_OK_PREV,
)


@numba.njit(cache=True, error_model="numpy")
def sensor_ok(x, value, count, value_row, age_row, count_row, stale_ticks):
    """Track one sensor: a NaN reading, or a counter that has not moved for
    ``stale_ticks``, is a fault; otherwise the reading is kept as the last valid one."""
    if count != x[count_row]:
        x[count_row] = count
        x[age_row] = 0.0
    else:
        x[age_row] += 1.0
    if math.isnan(value) or x[age_row] > stale_ticks:
        return False
    x[value_row] = value
    return True


@numba.njit(cache=True, error_model="numpy")
def log_faults(x, k, t, force_ok, angle_ok, force_read, angle_read, events):
    """Log each onset of a fault in ``events`` (tick, sensor 0 = force / 1 = angle, kind
    0 = NaN / 1 = stale; rows beyond its size are counted, not kept), mark the failed
    sensor untrusted, and latch the safe state at the first fault (time t [s], the last
    valid force [N])."""
    checks = (
        (0, force_ok, force_read, X_F_OK_PREV, X_F_BAD),
        (1, angle_ok, angle_read, X_TH_OK_PREV, X_TH_BAD),
    )
    for sensor, ok, value, ok_row, bad_row in checks:
        if not ok and x[ok_row] > 0.0:
            slot = int(x[X_EVENTS])
            if slot < events.shape[0]:
                events[slot, 0] = k
                events[slot, 1] = sensor
                events[slot, 2] = 0.0 if math.isnan(value) else 1.0
            x[X_EVENTS] += 1.0
        x[ok_row] = 1.0 if ok else 0.0
        if not ok:
            x[bad_row] = 1.0
    if x[X_FAULT] == 0.0 and (x[X_F_BAD] > 0.0 or x[X_TH_BAD] > 0.0):
        x[X_FAULT] = 1.0
        x[X_FAULT_T] = t
        x[X_F_AT_FAULT] = x[X_F_LAST]
        x[X_L_PREV] = math.nan  # the length estimate starts on the next safe tick


@numba.njit(cache=True, error_model="numpy")
def safe_command(x, p, t, encoder_m, rate):
    """The safe state's speed command [m/s] at time t [s] from the encoder's length [m];
    returns it with the ramp's share left (1 at the fault, 0 once released). Releases the
    clutch (``X_RELEASED``) at the ramp's end, or at once when both sensors have failed."""
    elapsed = t - x[X_FAULT_T]
    share = max(0.0, 1.0 - elapsed / p[P_RAMP])
    if elapsed >= p[P_RAMP] - 0.5 / rate:  # the tick at the ramp's end, whatever rounding
        share = 0.0
    if share == 0.0 or (x[X_F_BAD] > 0.0 and x[X_TH_BAD] > 0.0):
        x[X_RELEASED] = 1.0
    if x[X_RELEASED] > 0.0:
        return 0.0, 0.0
    ks = p[P_KS]
    if x[X_F_BAD] > 0.0:  # the geometry of the Hall angle and the encoder give the force
        length = mount_length(p, math.radians(x[X_TH_LAST]))
        force = ks * (length - encoder_m)
    else:  # the load cell and the encoder give the length
        force = x[X_F_LAST]
        length = encoder_m + force / ks
    if math.isnan(x[X_L_PREV]):  # first safe tick: the rate from the last knee speed
        x[X_LDOT] = moment_arm(p, math.radians(x[X_TH_LAST])) * x[X_SPEED]
    else:
        step = (length - x[X_L_PREV]) * rate
        x[X_LDOT] += (step - x[X_LDOT]) / (1.0 + p[P_SPEED_FILTER] * rate)
    x[X_L_PREV] = length
    target = share * x[X_F_AT_FAULT]
    return x[X_LDOT] + (force - target) / (ks * p[P_LOOP]), share
