"""The simulated Robot V joint, the plant every evaluation goes through.

A plant takes a batch of parameter vectors and returns their errors and, on request, their
trajectories: the interface a real robot (or a process serving one) would implement. One
evaluation is [rutter-insect]'s value function (§II.E): a short diagnostic, then the data played
twice, the error on the second playing. The simulated robot is a fitting objective
(:class:`myodrive.fitting.objective.Objective`): its error is logged as ``error_deg2``,
with the extra ``rms_deg``.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from myodrive.errors import ParameterError
from myodrive.insect.data import TICKS_PER_SAMPLE, InsectData
from myodrive.insect.kernel import run_lanes, simulate_batch
from myodrive.insect.layout import (
    FIELD_NAMES,
    LANES,
    N_SETTINGS,
    S_FS_TICK,
    S_HOLD_TICKS,
    S_PULSE_MAX_S,
    S_PWM_STEPS,
    S_RELEASE,
    S_THR_DEP,
    S_THR_LEV,
)
from myodrive.insect.robot import RobotParams
from myodrive.insect.transform import KIND_CODE, ParameterSpace, TransformKind
from myodrive.recording import FloatArray

N_PLAYS = 2
# Diagnostic, in PWM periods: vent both, inflate depressor at 50 %, inflate levator at 50 %,
# vent both. It shows that valves, sensors and joint respond, and sets the start state.
DIAGNOSTIC_PERIODS = (
    (20, (0.0, 0.0), (1.0, 1.0)),
    (20, (0.0, 0.5), (1.0, 0.0)),
    (20, (0.5, 0.0), (0.0, 1.0)),
    (20, (0.0, 0.0), (1.0, 1.0)),
)


def diagnostic_schedule() -> tuple[FloatArray, FloatArray]:
    """(inlet duty, exhaust duty), each (2, ticks), for the diagnostic (1.43 s at 559 Hz)."""
    inlet, exhaust = [], []
    for periods, duty_in, duty_ex in DIAGNOSTIC_PERIODS:
        ticks = periods * TICKS_PER_SAMPLE
        inlet.append(np.repeat(np.array(duty_in)[:, None], ticks, axis=1))
        exhaust.append(np.repeat(np.array(duty_ex)[:, None], ticks, axis=1))
    return np.ascontiguousarray(np.hstack(inlet)), np.ascontiguousarray(np.hstack(exhaust))


def spike_thresholds(data: InsectData, fraction: float = 0.3) -> tuple[float, float]:
    """Pulse-per-spike thresholds [mV]: ``fraction`` of each channel's spike amplitude (the
    99.5th percentile of |EMG|). This lies above the antagonist's crosstalk (about 12 % of
    its spikes) and the low-level pre-burst episodes, so they open no valve
    ([rutter-insect], §IV)."""
    if not 0 < fraction < 1:
        raise ParameterError(f"threshold fraction must lie in (0, 1), got {fraction}")
    amplitude = np.percentile(np.abs(data.emg.data), 99.5, axis=1)
    return float(fraction * amplitude[0]), float(fraction * amplitude[1])


@dataclass(frozen=True)
class Evaluation:
    """Result of evaluating a batch of B parameter vectors.

    Attributes
    ----------
    errors
        Sum of squared differences [deg^2] over the last playing, (B,).
    rms_deg
        Root mean square difference [deg], (B,).
    n_samples
        Reference samples in the error.
    trajectories
        When requested: field name -> (B, ticks) arrays at the control rate (see
        :data:`myodrive.insect.kernel.FIELD_NAMES`), diagnostic included.
    """

    errors: FloatArray
    rms_deg: FloatArray
    n_samples: int
    trajectories: dict[str, FloatArray] = field(default_factory=dict)

    @property
    def extras(self) -> dict[str, FloatArray]:
        """The extra measures of a fitting objective: ``rms_deg``."""
        return {"rms_deg": self.rms_deg}


class SimulatedRobot:
    """The simulated Robot V CTr joint, a fitting objective
    (:class:`~myodrive.fitting.objective.Objective`).

    Parameters
    ----------
    data
        Preprocessed data (:func:`myodrive.insect.data.prepare`).
    reference
        ``"full"`` (the animal's angle) or ``"quarter"`` (same mean, 1/4 range).
    kind
        Transform: ``"standard"``, ``"pulse"`` or ``"dynamic"``.
    robot
        Physical parameters.
    noise
        Sensor noise, supply ripple and start-angle spread on (hardware-like) or off.
    seed
        Seed of the evaluation noise: evaluation i of a plant uses a seed drawn from it, so
        repeated evaluations differ as on hardware but a rerun reproduces every bit.
    hold_s
        Dynamic exhaust: how long after the last inlet command a muscle counts as active [s].
    pulse_max_s
        Pulse-per-spike: longest pulse [s].
    """

    OBJECTIVE = "insect-ctr"
    error_name = "error_deg2"
    extra_names = ("rms_deg",)

    def __init__(
        self,
        data: InsectData,
        reference: str = "full",
        kind: TransformKind = "standard",
        robot: RobotParams | None = None,
        noise: bool = True,
        seed: int = 0,
        hold_s: float = 0.15,
        pulse_max_s: float = 0.1,
    ) -> None:
        self.data = data
        self.reference_name = reference
        self.reference = np.ascontiguousarray(data.reference(reference))
        self.space = ParameterSpace.of(kind)
        self.robot = robot or RobotParams()
        self.noise = bool(noise)
        if hold_s < 0 or pulse_max_s <= 0:
            raise ParameterError("hold_s must be >= 0 and pulse_max_s > 0")
        self.emg = np.ascontiguousarray(data.emg.data)
        self.diag_in, self.diag_ex = diagnostic_schedule()
        self.diagnostic = np.ascontiguousarray(np.vstack((self.diag_in, self.diag_ex)))
        thresholds = spike_thresholds(data)
        self.settings = np.zeros(N_SETTINGS)
        self.settings[S_FS_TICK] = data.control_rate_hz
        self.settings[S_THR_LEV], self.settings[S_THR_DEP] = thresholds
        self.settings[S_RELEASE] = 0.5
        self.settings[S_HOLD_TICKS] = round(hold_s * data.control_rate_hz)
        self.settings[S_PULSE_MAX_S] = pulse_max_s
        self.settings[S_PWM_STEPS] = self.robot.schedule().ratio("pwm")
        self._packed = self.robot.packed()
        self._rng = np.random.default_rng(seed)
        self.evaluations = 0

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names of the transform."""
        return self.space.names

    @property
    def lower(self) -> FloatArray:
        """Lower bounds of the parameters."""
        return self.space.lower

    @property
    def upper(self) -> FloatArray:
        """Upper bounds of the parameters."""
        return self.space.upper

    @property
    def start(self) -> FloatArray:
        """The hand-chosen start point."""
        return self.space.initial

    def describe(self) -> dict[str, Any]:
        """Identity: transform, reference, noise, and a SHA-256 of every number an
        evaluation reads besides the parameters and [rutter-insect] (data, reference, settings,
        robot)."""
        digest = hashlib.sha256()
        for part in (self.emg, self.reference, self.diagnostic, self.settings, self._packed):
            digest.update(np.ascontiguousarray(part, dtype=np.float64).tobytes())
        return {
            "objective": self.OBJECTIVE,
            "transform": self.space.kind,
            "reference": self.reference_name,
            "noise": self.noise,
            "sha256": digest.hexdigest(),
        }

    @property
    def n_ticks(self) -> int:
        """Control ticks per evaluation (diagnostic + 2 playings)."""
        return int(self.diag_in.shape[1] + N_PLAYS * self.emg.shape[1])

    def draw_seeds(self, count: int) -> np.ndarray:
        """Noise seeds for the next ``count`` evaluations (advances the plant's generator)."""
        return self._rng.integers(0, 2**63, size=count, dtype=np.uint64)

    def evaluate(
        self, vectors: FloatArray, *, trajectories: bool = False, seeds: ArrayLike | None = None
    ) -> Evaluation:
        """Errors of a batch (B, d); trajectories (B, ticks) per field on request."""
        batch = self.space.check(vectors)
        blocks = self.space.kernel_block(batch)
        if seeds is None:
            seed_array = self.draw_seeds(batch.shape[0])
        else:
            seed_array = np.asarray(seeds, dtype=np.uint64).reshape(-1)
            if seed_array.size != batch.shape[0]:
                raise ParameterError(f"{seed_array.size} seeds for {batch.shape[0]} vectors")
        kind = KIND_CODE[self.space.kind]
        traces: dict[str, FloatArray] = {}
        common = (
            self.settings,
            self._packed,
            self.emg,
            self.diagnostic,
            self.reference,
            N_PLAYS,
        )
        if trajectories:
            parts = [
                run_lanes(
                    blocks[i : i + LANES],
                    kind,
                    *common,
                    seed_array[i : i + LANES],
                    self.noise,
                    True,
                )
                for i in range(0, batch.shape[0], LANES)
            ]
            errors = np.concatenate([part[0] for part in parts])
            stacked = np.concatenate([part[1] for part in parts])
            traces = {name: stacked[:, :, i] for i, name in enumerate(FIELD_NAMES)}
        else:
            errors = simulate_batch(blocks, kind, *common, seed_array, self.noise)
        self.evaluations += batch.shape[0]
        n = self.reference.size
        return Evaluation(
            errors=errors, rms_deg=np.sqrt(errors / n), n_samples=n, trajectories=traces
        )
