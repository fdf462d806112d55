"""The insect paper's preprocessing (§II.A), built from the data layer's steps.

Slow all times by sqrt(20) (dynamic similarity for a robot 20 times the animal's size:
10 kHz -> 2236 Hz, 250 Hz -> 55.9 Hz); low-pass the EMG (224 Hz pass, 279.5 Hz stop) and
resample it to 559 Hz (exactly a quarter of 2236 Hz, and ten times the angle's rate);
low-pass the angle (5.59 Hz pass, 8.94 Hz stop); trim both to 7 whole steps (13.5 s at the
robot's time base) so the data can be played repeatedly without a jump. The filtering is
offline (zero-phase), as [rutter-insect] prepared its data before playing it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from myodrive.errors import LengthMismatchError, ParameterError
from myodrive.preprocess import LowpassSpec, Pipeline, Resample, TimeScale, cycle_window
from myodrive.recording import FloatArray, Recording

LENGTH_RATIO = 20.0
SLOW_BY = math.sqrt(LENGTH_RATIO)
TICKS_PER_SAMPLE = 10  # valve-duty updates per angle sample (and per PWM period)
N_STEPS = 7

EMG_STOP_HZ = 279.5  # the EMG low-pass's stop edge, at the robot's time base
EMG_PIPELINE = Pipeline(
    steps=[
        TimeScale(length_ratio=LENGTH_RATIO),
        LowpassSpec(pass_hz=224.0, stop_hz=EMG_STOP_HZ),
        Resample(fs_hz=559.0),
    ]
)
ANGLE_PIPELINE = Pipeline(
    steps=[TimeScale(length_ratio=LENGTH_RATIO), LowpassSpec(pass_hz=5.59, stop_hz=8.94)]
)


@dataclass(frozen=True)
class InsectData:
    """Preprocessed data, ready to be played through the robot.

    Attributes
    ----------
    emg
        Levator and depressor EMG [mV] at the control rate (559 Hz), unrectified.
    angle
        Animal CTr angle [deg] at the angle rate (55.9 Hz), 7 whole steps.
    quarter
        The quarter-range reference: same mean, 1/4 of the range [deg].
    """

    emg: Recording
    angle: Recording
    quarter: Recording

    @property
    def control_rate_hz(self) -> float:
        """Valve-duty update rate [Hz] (559.02)."""
        return self.emg.fs

    @property
    def pwm_rate_hz(self) -> float:
        """PWM carrier [Hz] = the angle rate (55.90)."""
        return self.angle.fs

    @classmethod
    def from_arrays(
        cls, emg: FloatArray, angle_deg: FloatArray, control_rate_hz: float
    ) -> InsectData:
        """Already-preprocessed data: EMG (2, n) [mV] at the control rate and the angle
        (n / 10,) [deg] at a tenth of it (for tests and for data prepared elsewhere)."""
        emg_rec = Recording(
            emg, control_rate_hz, ("levator", "depressor"), ("mV", "mV"), name="emg"
        )
        angle = Recording(
            angle_deg, control_rate_hz / TICKS_PER_SAMPLE, ("CTr",), ("deg",), name="angle"
        )
        if emg_rec.n_samples != TICKS_PER_SAMPLE * angle.n_samples:
            raise LengthMismatchError(
                f"{emg_rec.n_samples} EMG samples for {angle.n_samples} angle samples: need "
                f"exactly {TICKS_PER_SAMPLE} per angle sample"
            )
        return cls(emg=emg_rec, angle=angle, quarter=quarter_range(angle))

    def reference(self, which: str) -> FloatArray:
        """The reference angle [deg]: ``"full"`` or ``"quarter"``."""
        if which == "full":
            return np.asarray(self.angle.data[0])
        if which == "quarter":
            return np.asarray(self.quarter.data[0])
        raise ParameterError(f"reference must be 'full' or 'quarter', got {which!r}")


def quarter_range(angle: Recording) -> Recording:
    """Same mean, a quarter of the range: ``mean + (angle - mean) / 4`` [deg]."""
    mean = angle.data.mean(axis=1, keepdims=True)
    return angle.replace(data=mean + (angle.data - mean) / 4.0, name="quarter")


def prepare(emg: Recording, angle: Recording, n_steps: int = N_STEPS) -> InsectData:
    """Run [rutter-insect]'s preprocessing on animal EMG (2 channels) and angle (1 channel).

    Raises
    ------
    LengthMismatchError
        The EMG and angle recordings do not start together or give no common window.
    """
    if emg.n_channels != 2 or angle.n_channels != 1:
        raise LengthMismatchError(
            f"need 2 EMG channels (levator, depressor) and 1 angle, got {emg.n_channels} "
            f"and {angle.n_channels}"
        )
    slow_emg = EMG_PIPELINE.apply(emg)
    slow_angle = ANGLE_PIPELINE.apply(angle)
    ratio = slow_emg.fs / slow_angle.fs
    if abs(ratio - TICKS_PER_SAMPLE) > 1e-9 * TICKS_PER_SAMPLE:
        raise ParameterError(
            f"EMG at {slow_emg.fs} Hz is not {TICKS_PER_SAMPLE}x the angle's {slow_angle.fs} Hz"
        )
    window = cycle_window(slow_angle, slow_angle.labels[0], n_cycles=n_steps)
    first = round((window.start_s - slow_angle.t0) * slow_angle.fs)
    count = round((window.stop_s - window.start_s) * slow_angle.fs)
    trimmed_angle = slow_angle.samples(first, first + count)
    emg_first = round((trimmed_angle.t0 - slow_emg.t0) * slow_emg.fs)
    emg_last = emg_first + TICKS_PER_SAMPLE * count
    if emg_first < 0 or emg_last > slow_emg.n_samples:
        raise LengthMismatchError("the EMG does not cover the angle's whole-step window")
    trimmed_emg = slow_emg.samples(emg_first, emg_last)
    meta = {"steps": n_steps, "step_periods_s": list(window.periods_s)}
    trimmed_angle = trimmed_angle.replace(metadata={**trimmed_angle.metadata, **meta})
    return InsectData(emg=trimmed_emg, angle=trimmed_angle, quarter=quarter_range(trimmed_angle))


def default_data() -> InsectData:
    """The built-in cockroach data, preprocessed."""
    from myodrive.datasets.cockroach import cockroach_ctr

    emg, angle = cockroach_ctr()
    return prepare(emg, angle)


def emg_ticks(data: InsectData) -> np.ndarray:
    """The EMG as a C-contiguous (2, n_ticks) array [mV] for the kernels."""
    return np.ascontiguousarray(data.emg.data)
