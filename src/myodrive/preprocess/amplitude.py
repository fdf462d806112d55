"""Amplitude steps: offset removal, full-wave rectification, moving RMS / MAV, and
normalisation to a reference contraction."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field

from myodrive.errors import LengthMismatchError, ParameterError
from myodrive.preprocess.base import StatelessStreamer, Step, Streamer
from myodrive.recording import FloatArray, Recording


class OffsetRemoval(Step):
    """Remove each channel's DC offset [channel unit].

    ``baseline_s`` = None: offline subtracts the whole-recording mean; the streaming form
    subtracts the running mean of every sample seen so far (the causal estimate of the
    same quantity). ``baseline_s`` = T: the offset is the mean of the first T seconds
    (a rest period); streaming uses the running mean until T has elapsed, then holds it.
    """

    kind: Literal["offset"] = "offset"
    baseline_s: float | None = Field(default=None, gt=0)

    def _offline(self, rec: Recording) -> Recording:
        n = rec.n_samples if self.baseline_s is None else samples_in(self.baseline_s, rec.fs)
        offset = rec.data[:, : min(n, rec.n_samples)].mean(axis=1, keepdims=True)
        return rec.with_data(rec.data - offset)

    def streamer(self, fs: float, n_channels: int) -> Streamer:
        limit = None if self.baseline_s is None else samples_in(self.baseline_s, fs)
        return _RunningOffset(fs, n_channels, limit)


def samples_in(duration_s: float, fs: float, cap: int = 2**62) -> int:
    """Number of samples (>= 1, at most ``cap``) in ``duration_s`` [s] at ``fs`` [Hz]."""
    return max(1, min(cap, round(min(duration_s * fs, float(cap)))))


MAX_WINDOW_SAMPLES = 10**7
"""Longest streaming moving window [samples] (its history is held in memory)."""


class _RunningOffset(Streamer):
    def __init__(self, fs: float, n_channels: int, limit: int | None) -> None:
        super().__init__(fs, n_channels)
        self.limit = limit
        self.total = np.zeros((n_channels, 1))
        self.count = 0

    def _process(self, block: FloatArray) -> FloatArray:
        n = block.shape[1]
        take = n if self.limit is None else max(0, min(n, self.limit - self.count))
        sums = self.total + np.cumsum(block[:, :take], axis=1)
        counts = self.count + np.arange(1, take + 1)
        means = np.empty_like(block)
        means[:, :take] = sums / counts
        if take:
            self.total = sums[:, -1:].copy()
            self.count += take
        means[:, take:] = self.total / max(self.count, 1)
        return block - means


class Rectify(Step):
    """Full-wave rectification: |x| [channel unit]."""

    kind: Literal["rectify"] = "rectify"

    def _offline(self, rec: Recording) -> Recording:
        return rec.with_data(np.abs(rec.data))

    def streamer(self, fs: float, n_channels: int) -> Streamer:
        return StatelessStreamer(fs, n_channels, np.abs)


class MovingWindow(Step):
    """Moving RMS or mean absolute value (MAV) over ``window_s`` [s].

    Offline the window is centred on each sample (an odd number of samples, shrinking at
    the ends); streaming it trails the current sample (shrinking at the start, where fewer
    samples exist).
    """

    kind: Literal["moving"] = "moving"
    window_s: float = Field(gt=0)
    statistic: Literal["rms", "mav"] = "rms"

    def n_window(self, fs: float) -> int:
        """Window length in samples at ``fs`` [Hz] (odd, >= 1)."""
        n = samples_in(self.window_s, fs)
        return n if n % 2 else n + 1

    def _power(self, x: FloatArray) -> FloatArray:
        return x * x if self.statistic == "rms" else np.abs(x)

    def _finish(self, mean: FloatArray) -> FloatArray:
        return np.sqrt(np.maximum(mean, 0.0)) if self.statistic == "rms" else mean

    def _offline(self, rec: Recording) -> Recording:
        # A centred window wider than 2 n_samples + 1 covers the whole recording from
        # every sample, as that width does: the result is the same.
        n = min(self.n_window(rec.fs), 2 * rec.n_samples + 1)
        half = n // 2
        padded = np.pad(self._power(rec.data), ((0, 0), (half, half)))
        k = np.arange(rec.n_samples)
        counts = np.minimum(k + half, rec.n_samples - 1) - np.maximum(k - half, 0) + 1
        return rec.with_data(self._finish(window_sums(padded, n) / counts))

    def streamer(self, fs: float, n_channels: int) -> Streamer:
        if self.n_window(fs) > MAX_WINDOW_SAMPLES:
            raise ParameterError(
                f"a moving window of {self.window_s} s at {fs} Hz holds {self.n_window(fs)} "
                f"samples; streaming holds at most {MAX_WINDOW_SAMPLES}"
            )
        return _TrailingWindow(self, fs, n_channels)


class _TrailingWindow(Streamer):
    def __init__(self, step: MovingWindow, fs: float, n_channels: int) -> None:
        super().__init__(fs, n_channels)
        self.step = step
        self.n = step.n_window(fs)
        self.history = np.zeros((n_channels, 0))
        self.seen = 0

    def _process(self, block: FloatArray) -> FloatArray:
        power = np.concatenate([self.history, self.step._power(block)], axis=1)
        lead = self.n - 1 - self.history.shape[1]  # zeros standing for samples before the start
        sums = window_sums(np.pad(power, ((0, 0), (lead, 0))), self.n)
        counts = np.minimum(self.seen + np.arange(1, block.shape[1] + 1), self.n)
        self.seen += block.shape[1]
        self.history = power[:, max(0, power.shape[1] - (self.n - 1)) :]
        return self.step._finish(sums / counts)


def window_sums(values: FloatArray, n: int) -> FloatArray:
    """Sums of every run of ``n`` consecutive samples along the last axis.

    Each sum adds the same ``n`` values in the same order wherever the run falls, so a
    signal streamed in chunks gives bit-identical sums to the whole signal (a running
    cumulative sum would not, and loses precision over long recordings).
    """
    windows = np.lib.stride_tricks.sliding_window_view(values, n, axis=-1)
    return np.asarray(windows.sum(axis=-1), dtype=np.float64)


class Normalise(Step):
    """Divide each channel by its reference value (same unit): the result is a fraction
    of a reference contraction (dimensionless, unit ``"1"``).

    ``reference`` holds one positive value per channel, for example each muscle's
    envelope maximum during a maximal voluntary contraction (:func:`reference_values`).
    """

    kind: Literal["normalise"] = "normalise"
    reference: list[float] = Field(min_length=1)

    def _scale(self, n_channels: int) -> FloatArray:
        values = np.asarray(self.reference, dtype=np.float64)
        if values.size != n_channels:
            raise LengthMismatchError(f"{values.size} reference values for {n_channels} channels")
        if not (np.isfinite(values).all() and (values > 0).all()):
            raise ParameterError(f"reference values must be finite and > 0, got {self.reference}")
        return values[:, np.newaxis]

    def _offline(self, rec: Recording) -> Recording:
        return rec.replace(
            data=rec.data / self._scale(rec.n_channels), units=("1",) * rec.n_channels
        )

    def causal(self, rec: Recording) -> Recording:
        return self.offline(rec)

    def streamer(self, fs: float, n_channels: int) -> Streamer:
        scale = self._scale(n_channels)
        return StatelessStreamer(fs, n_channels, lambda block: block / scale)


def reference_values(
    reference: Recording,
    statistic: Literal["max", "percentile", "mean"] = "max",
    percentile: float = 99.0,
) -> list[float]:
    """Per-channel reference [channel unit] from a reference contraction (its envelope).

    ``"max"`` is [fleischer2006]'s s_max; ``"percentile"`` is robust to a single artefact.
    """
    if not 0 < percentile <= 100 or not math.isfinite(percentile):
        raise ParameterError(f"percentile must lie in (0, 100], got {percentile}")
    if statistic == "max":
        values = np.nanmax(reference.data, axis=1)
    elif statistic == "percentile":
        values = np.nanpercentile(reference.data, percentile, axis=1)
    elif statistic == "mean":
        values = np.nanmean(reference.data, axis=1)
    else:
        raise ParameterError(f"unknown statistic {statistic!r}")
    if not (values > 0).all():
        raise ParameterError(
            f"reference contraction {reference.name!r} gives a non-positive reference: {values}"
        )
    return [float(v) for v in values]
