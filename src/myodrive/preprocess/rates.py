"""Changing the time base: rational resampling with anti-aliasing, and time scaling for
dynamic similarity."""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Literal

import numpy as np
from pydantic import Field, model_validator
from scipy import signal

from myodrive.errors import ParameterError
from myodrive.preprocess.base import Step, Streamer
from myodrive.recording import FloatArray, Recording, check_sampling_rate


def rational_ratio(fs_in: float, fs_out: float, max_denominator: int = 1000) -> Fraction:
    """``up / down`` closest to ``fs_out / fs_in`` with ``down <= max_denominator``.

    The output rate is then exactly ``fs_in * up / down`` [Hz]; for the insect paper's
    2236.07 Hz -> 559.02 Hz (both the 10 kHz and the 250 Hz rates slowed by sqrt(20)) the
    ratio is exactly 1/4.
    """
    fs_in = check_sampling_rate(fs_in, "input rate")
    fs_out = check_sampling_rate(fs_out, "output rate")
    quotient = fs_out / fs_in
    if not math.isfinite(quotient):
        raise ParameterError(f"{fs_out} Hz from {fs_in} Hz: the ratio of the rates overflows")
    ratio = Fraction(quotient).limit_denominator(max_denominator)
    if ratio <= 0:
        raise ParameterError(f"{fs_out} Hz from {fs_in} Hz has no usable rational ratio")
    return ratio


def antialias_fir(up: int, down: int) -> FloatArray:
    """The Kaiser-window FIR that ``scipy.signal.resample_poly`` uses (gain ``up``)."""
    max_rate = max(up, down)
    half_len = 10 * max_rate
    taps = signal.firwin(2 * half_len + 1, 1.0 / max_rate, window=("kaiser", 5.0))
    return np.asarray(taps * up)


MAX_RATIO_TERM = 10_000
"""Largest ``up`` or ``down`` of a resampling ratio (the FIR has 20 x that many taps)."""
MAX_OUTPUT_SAMPLES = 10**8
"""Most output samples per channel of one offline resampling."""


class Resample(Step):
    """Rational resampling to ``fs_hz`` [Hz] with an anti-aliasing FIR.

    The output rate is ``fs_in * up / down`` with ``up / down`` the closest fraction to
    the requested ratio with ``down <= max_denominator`` (and ``up, down <=``
    :data:`MAX_RATIO_TERM`). The relative difference between
    requested and obtained rates must stay within ``tolerance``. Offline: zero-phase
    polyphase filtering (``scipy.signal.resample_poly``). Streaming: the same FIR applied
    causally, so the output lags by ``(len(fir) - 1) / 2`` samples of the upsampled rate.
    """

    kind: Literal["resample"] = "resample"
    fs_hz: float = Field(gt=0)
    max_denominator: int = Field(default=1000, ge=1)
    tolerance: float = Field(default=1e-3, gt=0)

    def ratio(self, fs: float) -> Fraction:
        """The rational ratio used at input rate ``fs`` [Hz]."""
        ratio = rational_ratio(fs, self.fs_hz, min(self.max_denominator, MAX_RATIO_TERM))
        if ratio.numerator > MAX_RATIO_TERM:
            raise ParameterError(
                f"{self.fs_hz} Hz from {fs} Hz needs up = {ratio.numerator}, more than "
                f"{MAX_RATIO_TERM}: resample in several steps"
            )
        obtained = fs * ratio.numerator / ratio.denominator
        if abs(obtained - self.fs_hz) > self.tolerance * self.fs_hz:
            raise ParameterError(
                f"{self.fs_hz} Hz from {fs} Hz: the best ratio {ratio} gives {obtained} Hz; "
                "raise max_denominator or tolerance"
            )
        return ratio

    def _offline(self, rec: Recording) -> Recording:
        ratio = self.ratio(rec.fs)
        up, down = ratio.numerator, ratio.denominator
        if up == down:
            return rec
        if rec.n_samples * up / down > MAX_OUTPUT_SAMPLES:
            raise ParameterError(
                f"resampling {rec.n_samples} samples by {up}/{down} gives more than "
                f"{MAX_OUTPUT_SAMPLES} samples per channel"
            )
        data = signal.resample_poly(rec.data, up, down, axis=-1)
        return rec.with_data(data, fs=rec.fs * up / down)

    def streamer(self, fs: float, n_channels: int) -> Streamer:
        ratio = self.ratio(fs)
        if ratio == 1:
            return _Relabel(fs, n_channels, fs)
        return PolyphaseStreamer(fs, n_channels, ratio.numerator, ratio.denominator)


_BATCH_VALUES = 2**22  # inputs gathered at once (channels x outputs x keep): 32 MiB


class PolyphaseStreamer(Streamer):
    """Causal rational resampler: upsample by ``up``, FIR, keep every ``down``-th sample.

    Output sample m is the FIR output at upsampled index ``m * down``; it is emitted as
    soon as the input sample it needs has arrived. The state is the last
    ``ceil(len(fir) / up)`` input samples and the index of the next output.
    """

    def __init__(self, fs: float, n_channels: int, up: int, down: int) -> None:
        super().__init__(fs, n_channels, fs * up / down)
        self.up, self.down = up, down
        self.fir = antialias_fir(up, down)
        self.keep = math.ceil(len(self.fir) / up)
        self.history = np.zeros((n_channels, self.keep))
        self.n_in = 0  # input samples consumed so far (the history starts at n_in - keep)
        self.next_out = 0

    def _process(self, block: FloatArray) -> FloatArray:
        extended = np.concatenate([self.history, block], axis=1)
        first_input = self.n_in - self.keep  # global index of extended[:, 0]
        self.n_in += block.shape[1]
        # Outputs whose upsampled index j = m * down has its newest input j // up received.
        last_out = (self.n_in * self.up - 1) // self.down
        indices = np.arange(self.next_out, last_out + 1)
        self.next_out = last_out + 1
        self.history = extended[:, -self.keep :]
        out = np.empty((self.n_channels, indices.size))
        batch = max(1, _BATCH_VALUES // (self.keep * self.n_channels))
        for start in range(0, indices.size, batch):
            part = indices[start : start + batch]
            out[:, start : start + part.size] = self._outputs(extended, first_input, part)
        return out

    def _outputs(self, extended: FloatArray, first_input: int, indices: np.ndarray) -> FloatArray:
        """FIR outputs at upsampled indices ``indices * down``, each from the ``keep``
        inputs it reaches: y[j] = sum_t fir[j - up i + ... ] (polyphase, zeros skipped)."""
        j = indices * self.down
        newest = j // self.up  # global index of the newest input each output uses
        phase = j - newest * self.up
        taps = np.arange(self.keep)
        tap_index = phase[:, None] + taps[None, :] * self.up
        coeff = np.where(
            tap_index < self.fir.size, self.fir[np.minimum(tap_index, self.fir.size - 1)], 0.0
        )
        local = (newest - first_input)[:, None] - taps[None, :]
        return np.asarray(np.einsum("cmt,mt->cm", extended[:, local], coeff))


class TimeScale(Step):
    """Dynamic-similarity time scaling: every time value multiplied by ``slow_by``.

    The samples are untouched; the sampling rate is divided by ``slow_by`` and ``t0``
    multiplied by it. Give ``slow_by`` directly or the ``length_ratio`` of model to
    animal, which gives ``slow_by = sqrt(length_ratio)`` (Froude similarity: a robot 20
    times the animal's size runs sqrt(20) = 4.47 times slower; 10 kHz becomes 2.236 kHz
    and 250 Hz becomes 55.9 Hz).
    """

    kind: Literal["timescale"] = "timescale"
    slow_by: float | None = Field(default=None, gt=0)
    length_ratio: float | None = Field(default=None, gt=0)

    @model_validator(mode="after")
    def _one_of(self) -> TimeScale:
        if (self.slow_by is None) == (self.length_ratio is None):
            raise ValueError("give exactly one of slow_by and length_ratio")
        return self

    @property
    def factor(self) -> float:
        """Time stretch factor (> 1 slows down)."""
        if self.slow_by is not None:
            return float(self.slow_by)
        return math.sqrt(float(self.length_ratio))  # type: ignore[arg-type]

    def _offline(self, rec: Recording) -> Recording:
        return rec.replace(fs=rec.fs / self.factor, t0=rec.t0 * self.factor)

    def causal(self, rec: Recording) -> Recording:
        return self.offline(rec)

    def streamer(self, fs: float, n_channels: int) -> Streamer:
        return _Relabel(fs, n_channels, fs / self.factor)


class _Relabel(Streamer):
    def _process(self, block: FloatArray) -> FloatArray:
        return block.copy()

    def __init__(self, fs: float, n_channels: int, fs_out: float) -> None:
        super().__init__(fs, n_channels, fs_out)
