"""Planar serial chain with a fixed base, derived by hand and checked by tests (energy is
conserved without input; inverse and forward dynamics agree).

Joint angles ``q`` are relative (q_0 from the x axis, q_i of link i from link i-1), positive
counter-clockwise; link i's absolute angle is phi_i = q_0 + ... + q_i. Gravity points to
-y. The equations of motion are ``M(q) qdd + h(q, qd) + G(q) = tau`` with

- M = sum_i m_i J_i^T J_i + I_i w_i w_i^T, J_i the Jacobian of link i's centre of mass,
  w_i = (1, ..., 1, 0, ...) (link i turns with every joint up to i);
- h = sum_i m_i J_i^T a_i, a_i the centre of mass's velocity-dependent acceleration
  -sum_{j<i} l_j phid_j^2 e(phi_j) - c_i phid_i^2 e(phi_i), e(phi) = (cos phi, sin phi);
- G = sum_i m_i g J_i^T (0, 1).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from myodrive.errors import LengthMismatchError
from myodrive.leg.anthropometry import Segment
from myodrive.recording import FloatArray

G_MS2 = 9.80665


def _kinematics(
    segments: Sequence[Segment], q: FloatArray
) -> tuple[FloatArray, list[FloatArray], FloatArray]:
    phi = np.cumsum(q)
    positions, jacobians = [], []
    n = len(segments)
    joint = np.zeros(2)
    for i, seg in enumerate(segments):
        e = np.array([np.cos(phi[i]), np.sin(phi[i])])
        positions.append(joint + seg.com_m * e)
        jac = np.zeros((2, n))
        for k in range(i + 1):
            lever = sum(
                (
                    segments[j].length_m * np.array([-np.sin(phi[j]), np.cos(phi[j])])
                    for j in range(k, i)
                ),
                np.zeros(2),
            )
            jac[:, k] = lever + seg.com_m * np.array([-np.sin(phi[i]), np.cos(phi[i])])
        jacobians.append(jac)
        joint = joint + seg.length_m * e
    return phi, jacobians, np.array(positions)


def terms(
    segments: Sequence[Segment], q: FloatArray, qd: FloatArray, g: float = G_MS2
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(M, h, G) of the chain at joint angles ``q`` [rad] and velocities ``qd`` [rad/s]."""
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    n = len(segments)
    if q.size != n or qd.size != n:
        raise LengthMismatchError(f"{q.size} angles / {qd.size} velocities for {n} segments")
    phi, jacobians, _ = _kinematics(segments, q)
    phid = np.cumsum(qd)
    mass = np.zeros((n, n))
    bias = np.zeros(n)
    gravity = np.zeros(n)
    for i, seg in enumerate(segments):
        w = np.zeros(n)
        w[: i + 1] = 1.0
        jac = jacobians[i]
        mass += seg.mass_kg * jac.T @ jac + seg.inertia_kgm2 * np.outer(w, w)
        accel = -seg.com_m * phid[i] ** 2 * np.array([np.cos(phi[i]), np.sin(phi[i])])
        for j in range(i):
            accel -= (
                segments[j].length_m * phid[j] ** 2 * np.array([np.cos(phi[j]), np.sin(phi[j])])
            )
        bias += seg.mass_kg * jac.T @ accel
        gravity += seg.mass_kg * g * jac.T @ np.array([0.0, 1.0])
    return mass, bias, gravity


def inverse_dynamics(
    segments: Sequence[Segment], q: FloatArray, qd: FloatArray, qdd: FloatArray
) -> FloatArray:
    """Joint torques [N m] that produce accelerations ``qdd`` [rad/s^2]."""
    mass, bias, gravity = terms(segments, q, qd)
    return np.asarray(mass @ np.asarray(qdd, dtype=float) + bias + gravity)


def forward_dynamics(
    segments: Sequence[Segment], q: FloatArray, qd: FloatArray, tau: FloatArray
) -> FloatArray:
    """Joint accelerations [rad/s^2] under joint torques ``tau`` [N m]."""
    mass, bias, gravity = terms(segments, q, qd)
    return np.asarray(np.linalg.solve(mass, np.asarray(tau, dtype=float) - bias - gravity))


def energy(segments: Sequence[Segment], q: FloatArray, qd: FloatArray, g: float = G_MS2) -> float:
    """Kinetic plus potential energy [J]."""
    mass, _, _ = terms(segments, q, qd, g)
    _, _, positions = _kinematics(segments, np.asarray(q, dtype=float))
    potential = sum(seg.mass_kg * g * positions[i, 1] for i, seg in enumerate(segments))
    qd = np.asarray(qd, dtype=float)
    return float(0.5 * qd @ mass @ qd + potential)
