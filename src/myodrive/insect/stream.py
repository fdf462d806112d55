"""Streaming runner: the robot joint driven one 559 Hz control tick at a time, with explicit
state, through the same compiled :func:`~myodrive.insect.kernel.tick` as the batch kernel.

This is the shape a real-time controller has: each tick it receives the next EMG sample of
each muscle and returns the valve duties, pressures and joint angle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from myodrive.errors import NonFiniteDataError
from myodrive.insect.kernel import tick
from myodrive.insect.lane import new_lanes
from myodrive.insect.layout import F_ANGLE, F_ANGLE_MEAS, F_DUTY, F_P, FIELD_NAMES, N_FIELDS
from myodrive.insect.plant import SimulatedRobot
from myodrive.insect.step import constants
from myodrive.recording import FloatArray


@dataclass(frozen=True)
class TickOutput:
    """What one tick produces (see :data:`myodrive.insect.kernel.FIELD_NAMES` for all)."""

    duty: tuple[float, float]
    pressure_kpa: tuple[float, float]
    angle_deg: float
    angle_measured_deg: float
    fields: FloatArray


class RobotStream:
    """One parameter set on the simulated joint, advanced tick by tick.

    Parameters
    ----------
    plant
        Supplies the robot, transform kind, settings and noise switch.
    vector
        The transform's parameter vector (``plant.space``).
    seed
        Noise seed (the same seed in :meth:`SimulatedRobot.evaluate` gives the same noise).
    """

    def __init__(self, plant: SimulatedRobot, vector: FloatArray, seed: int) -> None:
        self.plant = plant
        self.blocks = plant.space.kernel_block(vector)
        self.seeds = np.array([seed], dtype=np.uint64)
        self.state, self.work, self._parameters = new_lanes(
            plant._packed, self.blocks, self.seeds, plant.noise
        )
        n_sub = plant.robot.substeps
        self._constants = constants(plant._packed, 1.0 / (plant.settings[0] * n_sub))
        self.k = 0
        self._out = np.zeros((N_FIELDS, 1))
        self._measured = np.zeros(1)
        self._forced = np.full(4, -1.0)

    def step(
        self,
        emg_levator: float,
        emg_depressor: float,
        forced: tuple[float, float, float, float] | None = None,
    ) -> TickOutput:
        """Advance one tick with the EMG samples [mV] (or forced inlet/exhaust duties)."""
        if not (np.isfinite(emg_levator) and np.isfinite(emg_depressor)):
            raise NonFiniteDataError(f"tick {self.k}: EMG sample is NaN or inf")
        self._forced[:] = forced if forced is not None else (-1.0, -1.0, -1.0, -1.0)
        tick(
            self.state,
            self.work,
            self._parameters,
            self._constants,
            _kind(self.plant),
            self.plant.settings,
            self.plant._packed,
            float(emg_levator),
            float(emg_depressor),
            self._forced,
            self.k,
            self.seeds,
            self.plant.noise,
            self._out,
            self._measured,
        )
        self.k += 1
        row = self._out[:, 0].copy()
        return TickOutput(
            duty=(float(row[F_DUTY]), float(row[F_DUTY + 1])),
            pressure_kpa=(float(row[F_P]), float(row[F_P + 1])),
            angle_deg=float(row[F_ANGLE]),
            angle_measured_deg=float(row[F_ANGLE_MEAS]),
            fields=row,
        )

    def run_evaluation(self) -> dict[str, FloatArray]:
        """The plant's diagnostic and two playings, tick by tick: field -> (ticks,) arrays."""
        rows = []
        diag_in, diag_ex = self.plant.diag_in, self.plant.diag_ex
        for k in range(diag_in.shape[1]):
            forced = (diag_in[0, k], diag_in[1, k], diag_ex[0, k], diag_ex[1, k])
            rows.append(self.step(0.0, 0.0, forced).fields)
        for _ in range(2):
            for d in range(self.plant.emg.shape[1]):
                rows.append(self.step(self.plant.emg[0, d], self.plant.emg[1, d]).fields)
        table = np.vstack(rows)
        return {name: table[:, i] for i, name in enumerate(FIELD_NAMES)}


def _kind(plant: SimulatedRobot) -> int:
    from myodrive.insect.transform import KIND_CODE

    return KIND_CODE[plant.space.kind]
