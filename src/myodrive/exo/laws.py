"""Pure compiled laws of the orthosis system: the intended motion, the knee's equation of
motion for each task, the actuator's geometry, the EMG-to-force curve and its inverse.
Knee angle: flexion [rad], 0 = straight; torques: extension positive [N m]."""

from __future__ import annotations

import math

import numba

from myodrive.exo.layout import (
    G_MS2,
    P_COM,
    P_DAMP,
    P_INERTIA,
    P_MASS,
    P_MOUNT_D,
    P_MOUNT_S,
    P_MOUNT_T,
    P_ONSET,
    P_PUSH,
    P_SHANK,
    P_SHARE_KNEE,
    P_TASK,
    P_THIGH,
    P_TRAIL,
    TASK_EXTENSION,
)


@numba.njit(cache=True, error_model="numpy")
def min_jerk(t, onset, duration, start, end):
    """Intended angle, speed and acceleration of a minimum-jerk motion (Flash & Hogan 1985)."""
    u = min(max((t - onset) / duration, 0.0), 1.0)
    inside = 1.0 if 0.0 < u < 1.0 else 0.0
    span = end - start
    angle = start + span * (10 * u**3 - 15 * u**4 + 6 * u**5)
    speed = inside * span * (30 * u**2 - 60 * u**3 + 30 * u**4) / duration
    accel = inside * span * (60 * u - 180 * u**2 + 120 * u**3) / duration**2
    return angle, speed, accel


@numba.njit(cache=True, error_model="numpy")
def task_terms(p, theta, omega, t):
    """(M, bias, gravity) of the knee's equation ``M th'' + bias = gravity - tau - c th'``.

    Extension (sitting, thigh on the chair, open chain): shank and foot swing about the
    knee, gravity flexes it by m g r cos(theta). Step (foot on the step, hip kept above it):
    the knee lifts the body at hip height h = sqrt(Ls^2 + Lt^2 + 2 Ls Lt cos theta), the
    trailing leg on the floor carrying a share that fades during push-off, the knee bearing
    its share of the weight's moment (the rest: trunk lean and hip extensors).
    Returns also the step's reaction force [N] (0 for the open chain)."""
    mass = p[P_MASS]
    if p[P_TASK] == TASK_EXTENSION:
        return p[P_INERTIA], 0.0, mass * G_MS2 * p[P_COM] * math.cos(theta), 0.0
    ls, lt = p[P_SHANK], p[P_THIGH]
    h = math.sqrt(ls * ls + lt * lt + 2 * ls * lt * math.cos(theta))
    dh = -ls * lt * math.sin(theta) / h
    ddh = -ls * lt * (math.cos(theta) * h - math.sin(theta) * dh) / (h * h)
    fade = max(0.0, 1.0 - max(t - p[P_ONSET], 0.0) / p[P_PUSH])
    weight = mass * G_MS2 * (1.0 - p[P_TRAIL] * fade)
    inertia = mass * dh * dh + p[P_INERTIA]
    return inertia, mass * dh * ddh * omega * omega, -p[P_SHARE_KNEE] * weight * dh, weight


@numba.njit(cache=True, error_model="numpy")
def attachment_distance(thigh_m, shank_m, offset_m, theta):
    """Distance [m] between the thigh attachment (offset, thigh_m) in the thigh frame and
    the shank attachment (offset, -shank_m) in the shank frame, turned by -theta about the
    knee (flexion theta [rad]; x anterior, y proximal)."""
    c, s = math.cos(theta), math.sin(theta)
    x = offset_m * c - shank_m * s
    y = -offset_m * s - shank_m * c
    return math.hypot(offset_m - x, thigh_m - y)


@numba.njit(cache=True, error_model="numpy")
def attachment_arm(thigh_m, shank_m, offset_m, theta):
    """The actuator's moment arm [m] = dL/dtheta: tension T extends the knee by T dL/dtheta."""
    h = 1e-6
    longer = attachment_distance(thigh_m, shank_m, offset_m, theta + h)
    return (longer - attachment_distance(thigh_m, shank_m, offset_m, theta - h)) / (2 * h)


@numba.njit(cache=True, error_model="numpy")
def mount_length(p, theta):
    """:func:`attachment_distance` of the packed orthosis [m]."""
    return attachment_distance(p[P_MOUNT_T], p[P_MOUNT_S], p[P_MOUNT_D], theta)


@numba.njit(cache=True, error_model="numpy")
def moment_arm(p, theta):
    """:func:`attachment_arm` of the packed orthosis [m]."""
    return attachment_arm(p[P_MOUNT_T], p[P_MOUNT_S], p[P_MOUNT_D], theta)


@numba.njit(cache=True, error_model="numpy")
def muscle_arm(arms, theta, n):
    """Muscle n's moment arm [m] interpolated from ``arms`` (3, grid) on 0..2.5 rad."""
    grid = arms.shape[1] - 1
    u = min(max(theta / 2.5, 0.0), 1.0) * grid
    i = min(int(u), grid - 1)
    f = u - i
    return arms[n, i] * (1 - f) + arms[n, i + 1] * f


@numba.njit(cache=True, error_model="numpy")
def force(s, s_max, a, f_max):
    """EMG-to-force [N]: (exp(A s/s_max) - 1) / (exp(A) - 1) f_max, linear as A -> 0."""
    x = s / s_max
    if abs(a) < 1e-6:
        return f_max * x
    return f_max * math.expm1(a * x) / math.expm1(a)


@numba.njit(cache=True, error_model="numpy")
def inverse_force(f, a, f_max):
    """Excitation [fraction of s_max] that makes force f [N]: the inverse of :func:`force`."""
    y = min(max(f / f_max, 0.0), 1.0)
    if abs(a) < 1e-6:
        return y
    return math.log1p(y * math.expm1(a)) / a


@numba.njit(cache=True, error_model="numpy")
def simulate_knee(p, theta, omega, torque, other, duration, t, dt=1e-3):
    """Flexion [rad] and speed [rad/s] of the task's knee model after ``duration`` [s] from
    (theta, omega) at time t under a constant extension torque [N m] and a constant other
    generalised force [N m, flexing] (RK4, steps of at most ``dt``): the Dynamic Human
    Body Model's forward simulation."""
    steps = max(1, math.ceil(duration / dt - 1e-9))
    h = duration / steps
    for _ in range(steps):
        k1v, k1a = omega, _accel(p, theta, omega, torque, other, t)
        k2v = omega + h / 2 * k1a
        k2a = _accel(p, theta + h / 2 * k1v, k2v, torque, other, t)
        k3v = omega + h / 2 * k2a
        k3a = _accel(p, theta + h / 2 * k2v, k3v, torque, other, t)
        k4v = omega + h * k3a
        k4a = _accel(p, theta + h * k3v, k4v, torque, other, t)
        theta += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        omega += h / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
    return theta, omega


@numba.njit(cache=True, error_model="numpy")
def _accel(p, theta, omega, torque, other, t):
    """Knee acceleration [rad/s^2] of ``M th'' + bias = gravity - torque - c th' + other``
    (torque extending, other flexing [N m])."""
    inertia, bias, gravity, _ = task_terms(p, theta, omega, t)
    return (gravity - bias - torque - p[P_DAMP] * omega + other) / inertia
