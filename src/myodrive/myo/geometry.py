"""Knee torque from muscle geometry in the sagittal plane (Fleischer et al. 2006).

Frames: knee joint centre at the origin; thigh frame with x anterior and y along the thigh
toward the hip; the shank frame coincides with it at full extension (knee angle 0) and turns
by -theta about z as the knee flexes by theta [rad] (flexion positive). Each muscle pulls
along the straight line from its insertion I (shank frame) to its origin O (thigh frame);
its knee torque is the z-component of I x F. Extension torque is positive.

Default points [m] are approximate attachment sites after the lower-limb model of Delp et
al. (1990, IEEE Trans Biomed Eng 37:757-767) for a 0.42 m thigh, reduced to straight lines
(no patella, no wrapping): the quadriceps act through the patellar tendon's insertion on the
tibial tuberosity, the hamstrings insert posteriorly below the knee. They give extensor
moment arms of 4.0-5.0 cm and flexor moment arms of 2-6 cm over 0-90 deg, within the ranges
measured in vivo (Herzog & Read 1993, J Anat 182:213-230; Buford et al. 1997, IEEE Trans
Rehabil Eng 5:367-379). The quadriceps pull through the patella (``via_m``), which keeps
their line of action anterior to the knee when it flexes. The tibialis anterior does not
cross the knee (zero torque).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from myodrive.errors import ParameterError
from myodrive.recording import FloatArray


@dataclass(frozen=True)
class MuscleGeometry:
    """Origin in the thigh frame and insertion in the shank frame [m] (x anterior, y proximal).

    ``via_m``: for the quadriceps, the patella [m], in a frame turning by half the knee
    angle (it slides around the femoral condyles): the force reaches the shank along the
    patellar tendon, from the insertion toward the patella, so it extends at every angle."""

    name: str
    origin_m: tuple[float, float]
    insertion_m: tuple[float, float]
    crosses_knee: bool = True
    via_m: tuple[float, float] | None = None


PATELLA = (0.05, 0.0)
DEFAULT_MUSCLES: dict[str, MuscleGeometry] = {
    "RF": MuscleGeometry("rectus femoris", (0.05, 0.42), (0.05, -0.06), via_m=PATELLA),
    "VL": MuscleGeometry("vastus lateralis", (0.035, 0.25), (0.05, -0.06), via_m=PATELLA),
    "VM": MuscleGeometry("vastus medialis", (0.03, 0.20), (0.05, -0.06), via_m=PATELLA),
    "ST": MuscleGeometry("semitendinosus", (-0.03, 0.42), (-0.02, -0.06)),
    "BF": MuscleGeometry("biceps femoris", (-0.03, 0.42), (-0.025, -0.045)),
    "GL": MuscleGeometry("gastrocnemius lateralis", (-0.025, 0.04), (-0.045, -0.40)),
    "TA": MuscleGeometry("tibialis anterior", (0.03, -0.10), (0.03, -0.38), crosses_knee=False),
}


def _shank_to_thigh(
    point: tuple[float, float], angle_rad: FloatArray
) -> tuple[FloatArray, FloatArray]:
    x, y = point
    c, s = np.cos(-angle_rad), np.sin(-angle_rad)
    return x * c - y * s, x * s + y * c


def moment_arm(muscle: MuscleGeometry, knee_angle_rad: ArrayLike) -> FloatArray:
    """Signed moment arm [m] about the knee (> 0 extends) at knee flexion angles [rad]."""
    theta = np.asarray(knee_angle_rad, dtype=np.float64)
    if not np.isfinite(theta).all() or np.any((theta < -0.2) | (theta > 2.8)):
        raise ParameterError("knee angle must be finite, in about -10..160 deg (given in rad)")
    if not muscle.crosses_knee:
        return np.zeros_like(theta)
    ix, iy = _shank_to_thigh(muscle.insertion_m, theta)
    if muscle.via_m is not None:
        ox, oy = _shank_to_thigh(muscle.via_m, theta / 2.0)
    else:
        ox, oy = muscle.origin_m[0] + 0.0 * theta, muscle.origin_m[1] + 0.0 * theta
    dx, dy = ox - ix, oy - iy
    length = np.hypot(dx, dy)
    return np.asarray((ix * dy - iy * dx) / length)


def knee_torque(
    forces_n: ArrayLike, muscles: list[MuscleGeometry], knee_angle_rad: ArrayLike
) -> FloatArray:
    """Knee torque [N m] (> 0 extends) from muscle forces [N] (muscles x samples)."""
    forces = np.atleast_2d(np.asarray(forces_n, dtype=np.float64))
    if forces.shape[0] != len(muscles):
        raise ParameterError(f"{forces.shape[0]} force rows for {len(muscles)} muscles")
    arms = np.vstack(
        [np.broadcast_to(moment_arm(m, knee_angle_rad), forces.shape[1:]) for m in muscles]
    )
    return np.asarray((arms * forces).sum(axis=0))


def actuator_torque(force_n: ArrayLike, moment_arm_m: float) -> FloatArray:
    """Torque [N m] of a linear actuator from its in-line force sensor [N] and moment arm [m]."""
    return np.asarray(np.asarray(force_n, dtype=np.float64) * float(moment_arm_m))
