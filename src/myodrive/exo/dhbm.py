"""The Dynamic Human Body Model for the open chain (sitting leg extension): the knee torque
from EMG, the body model simulated forward over short steps from the current kinematics.

The paper's DHBM takes the supported knee's torque from the myoprocessor and every other
joint torque and contact force from inverse dynamics on the current kinematics, holds them
for a step of 20 ms, and simulates the body model forward; the resulting knee angle is the
target of the position loop. Sitting with the thigh on the chair, the only moving segment
is the shank with the foot and no other joint or contact acts on it, so the model is the
knee's equation ``I th'' = m g r cos(th) - tau_knee - c th'`` (flexion th [rad], 0 =
straight, pi/2 = hanging; tau extension positive [N m]), the case the paper found the DHBM
to handle. Segment parameters come from Winter's table (:mod:`myodrive.leg.anthropometry`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from myodrive.errors import LengthMismatchError, NonFiniteDataError, ParameterError
from myodrive.exo import laws, layout
from myodrive.exo.model import task_geometry
from myodrive.exo.params import WearerParams
from myodrive.recording import FloatArray

G_MS2 = 9.80665


@dataclass(frozen=True)
class OpenChain:
    """Shank and foot swinging about the knee: mass [kg], centre of mass from the knee [m],
    inertia about the knee [kg m^2], knee damping [N m s/rad]."""

    mass_kg: float
    com_m: float
    inertia_kgm2: float
    damping_nms: float = 1.0

    @classmethod
    def of(cls, body_mass_kg: float = 75.0, height_m: float = 1.75) -> OpenChain:
        """The open chain of a person (Winter 2009; the foot's mass at the ankle)."""
        wearer = WearerParams(body_mass_kg=body_mass_kg, height_m=height_m)
        geo = task_geometry("extension", wearer)
        return cls(geo["mass"], geo["com"], geo["inertia"], wearer.knee_damping_nms)

    def gravity_nm(self, flexion_rad: ArrayLike) -> FloatArray:
        """Gravity's flexing torque about the knee [N m]."""
        return np.asarray(self.mass_kg * G_MS2 * self.com_m * np.cos(flexion_rad))

    def inverse(self, flexion: ArrayLike, speed: ArrayLike, accel: ArrayLike) -> FloatArray:
        """The extension torque [N m] that gives the motion (flexion [rad], its speed
        [rad/s] and acceleration [rad/s^2])."""
        theta, omega, alpha = (np.asarray(v, dtype=float) for v in (flexion, speed, accel))
        return np.asarray(
            self.gravity_nm(theta) - self.inertia_kgm2 * alpha - self.damping_nms * omega
        )

    def packed(self) -> FloatArray:
        """The model as the orthosis kernel's packed constants (extension task)."""
        p = np.zeros(layout.N_P)
        p[layout.P_TASK] = layout.TASK_EXTENSION
        p[layout.P_MASS], p[layout.P_COM] = self.mass_kg, self.com_m
        p[layout.P_INERTIA], p[layout.P_DAMP] = self.inertia_kgm2, self.damping_nms
        return p

    def forward(
        self, flexion: float, speed: float, torque_nm: float, duration_s: float, dt: float = 1e-3
    ) -> tuple[float, float]:
        """Flexion [rad] and speed [rad/s] after ``duration_s`` under a constant extension
        torque (RK4 in steps of at most ``dt``; no joint limits: a prediction, not the
        leg). The same law the orthosis controller runs (:func:`laws.simulate_knee`)."""
        theta, omega = laws.simulate_knee(
            self.packed(), float(flexion), float(speed), float(torque_nm), 0.0, duration_s, 0.0, dt
        )
        return float(theta), float(omega)


def predict_steps(
    model: OpenChain,
    flexion: FloatArray,
    torque_nm: FloatArray,
    fs: float,
    horizon_s: float = 0.02,
) -> FloatArray:
    """The DHBM's predictions: at every sample k, from the measured flexion [rad] and its
    backward-difference speed, the model simulated ``horizon_s`` ahead under the EMG torque
    of sample k held constant; element k is the prediction for sample k + horizon x fs
    (NaN where no earlier sample gives a speed)."""
    theta = np.asarray(flexion, dtype=float)
    torque = np.asarray(torque_nm, dtype=float)
    if theta.shape != torque.shape or theta.ndim != 1:
        raise LengthMismatchError(f"flexion {theta.shape} and torque {torque.shape} differ")
    if not (np.isfinite(theta).all() and np.isfinite(torque).all()):
        raise NonFiniteDataError("flexion or torque holds NaN or inf")
    if fs <= 0 or horizon_s <= 0:
        raise ParameterError("fs and horizon_s must be > 0")
    predicted = np.full(theta.size, np.nan)
    speed = np.zeros(theta.size)
    speed[1:] = np.diff(theta) * fs  # causal: the last two samples
    for k in range(1, theta.size):
        predicted[k] = model.forward(theta[k], speed[k], torque[k], horizon_s)[0]
    return predicted
