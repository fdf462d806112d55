"""The :class:`Recording`: channels x samples at one sampling rate, with labels and units.

A Recording is immutable: every operation returns a new one. Channels sampled at
different rates never share a Recording; a loader returns one Recording per rate
group, and combining them needs an explicit resample
(:func:`myodrive.preprocess.resample`).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myodrive.errors import (
    ChannelError,
    EmptyRecordingError,
    LengthMismatchError,
    NonFiniteDataError,
    RecordingError,
    SamplingRateError,
)

FloatArray = NDArray[np.float64]


def check_sampling_rate(fs: object, what: str = "sampling rate") -> float:
    """Return ``fs`` [Hz] as a float, or raise :class:`SamplingRateError`.

    Parameters
    ----------
    fs
        Candidate sampling rate [Hz]; must be a finite real number > 0.
    what
        Name used in the error message.
    """
    if fs is None:
        raise SamplingRateError(f"{what} is missing")
    if isinstance(fs, bool) or not isinstance(fs, int | float | np.integer | np.floating):
        raise SamplingRateError(f"{what} must be a number in Hz, got {fs!r}")
    value = float(fs)
    if not math.isfinite(value) or value <= 0.0:
        raise SamplingRateError(f"{what} must be finite and > 0 Hz, got {value!r}")
    return value


@dataclass(frozen=True, eq=False)
class Recording:
    """Uniformly sampled multichannel signal.

    Parameters
    ----------
    data
        Samples, shape ``(n_channels, n_samples)``, converted to float64. A 1-D array is
        taken as one channel.
    fs
        Sampling rate [Hz], finite and > 0.
    labels
        One unique, non-empty label per channel.
    units
        One unit string per channel (for example ``"mV"``, ``"deg"``, ``"kgf"``); defaults
        to ``""`` (dimensionless) for every channel.
    t0
        Time of the first sample [s].
    name
        Short name of the recording (a trial, a rate group).
    metadata
        Free metadata (JSON-serialisable values are kept by every writer).
    missing_allowed
        NaN marks missing samples only where a loader reports them; set it to True only
        when the source says samples are missing. inf is never allowed.

    Raises
    ------
    RecordingError
        Wrong shape; :class:`EmptyRecordingError` for no channel or no sample,
        :class:`SamplingRateError`, :class:`ChannelError`,
        :class:`LengthMismatchError`, :class:`NonFiniteDataError` for the specific cases.
    """

    data: FloatArray
    fs: float
    labels: tuple[str, ...]
    units: tuple[str, ...] = ()
    t0: float = 0.0
    name: str = "recording"
    metadata: Mapping[str, Any] = field(default_factory=dict)
    missing_allowed: bool = False

    def __post_init__(self) -> None:
        try:
            array = np.array(self.data, dtype=np.float64, copy=True)
        except (TypeError, ValueError) as exc:
            raise RecordingError(f"samples are not numeric: {exc}") from exc
        if array.ndim == 1:
            array = array[np.newaxis, :]
        if array.ndim != 2:
            raise RecordingError(
                f"samples must be 2-D (channels x samples), got shape {array.shape}"
            )
        if array.shape[0] == 0 or array.shape[1] == 0:
            raise EmptyRecordingError(
                f"a recording needs at least one channel and one sample, got shape {array.shape}"
            )
        array.setflags(write=False)
        object.__setattr__(self, "data", array)
        object.__setattr__(self, "fs", check_sampling_rate(self.fs))
        t0 = float(self.t0)
        if not math.isfinite(t0):
            raise RecordingError(f"start time t0 must be finite, got {t0!r}")
        object.__setattr__(self, "t0", t0)
        labels = tuple(str(label) for label in self.labels)
        if len(labels) != array.shape[0]:
            raise LengthMismatchError(f"{len(labels)} labels for {array.shape[0]} channels")
        if any(not label.strip() for label in labels):
            raise ChannelError("channel labels must be non-empty")
        if len(set(labels)) != len(labels):
            duplicates = sorted({lab for lab in labels if labels.count(lab) > 1})
            raise ChannelError(f"channel labels must be unique, repeated: {duplicates}")
        object.__setattr__(self, "labels", labels)
        units = tuple(str(unit) for unit in self.units) if self.units else ("",) * len(labels)
        if len(units) != len(labels):
            raise LengthMismatchError(f"{len(units)} units for {len(labels)} channels")
        object.__setattr__(self, "units", units)
        if np.isinf(array).any():
            raise NonFiniteDataError("samples hold inf")
        if not self.missing_allowed and np.isnan(array).any():
            raise NonFiniteDataError(
                "samples hold NaN; only a loader that reports missing samples may pass "
                "missing_allowed=True"
            )
        object.__setattr__(self, "metadata", dict(self.metadata))

    @property
    def n_channels(self) -> int:
        """Number of channels."""
        return int(self.data.shape[0])

    @property
    def n_samples(self) -> int:
        """Number of samples per channel."""
        return int(self.data.shape[1])

    @property
    def duration_s(self) -> float:
        """Duration [s] = n_samples / fs."""
        return self.n_samples / self.fs

    @property
    def nan_counts(self) -> tuple[int, ...]:
        """Number of missing (NaN) samples per channel."""
        return tuple(int(n) for n in np.isnan(self.data).sum(axis=1))

    def times(self) -> FloatArray:
        """Sample times [s]: ``t0 + k / fs`` for k = 0 .. n_samples - 1 (no accumulation)."""
        return self.t0 + np.arange(self.n_samples, dtype=np.float64) / self.fs

    def index(self, label: str) -> int:
        """Position of the channel called ``label``; :class:`ChannelError` if absent."""
        try:
            return self.labels.index(label)
        except ValueError:
            folded = {x.casefold(): x for x in self.labels}
            close = [folded[c] for c in difflib.get_close_matches(label.casefold(), folded)]
            hint = f"; closest: {close}" if close else ""
            raise ChannelError(
                f"no channel {label!r} in {self.name!r}; channels are {list(self.labels)}{hint}"
            ) from None

    def channel(self, label: str) -> FloatArray:
        """Samples of one channel (read-only view) in its unit."""
        row: FloatArray = self.data[self.index(label)]
        return row

    def unit(self, label: str) -> str:
        """Unit of one channel."""
        return self.units[self.index(label)]

    def select(self, labels: Iterable[str]) -> Recording:
        """New Recording holding only ``labels``, in the order given."""
        wanted = list(labels)
        if not wanted:
            raise ChannelError("select needs at least one channel label")
        rows = [self.index(label) for label in wanted]
        return self.replace(
            data=self.data[rows],
            labels=tuple(wanted),
            units=tuple(self.units[i] for i in rows),
        )

    def between(self, start_s: float | None = None, stop_s: float | None = None) -> Recording:
        """Samples with ``start_s <= t < stop_s`` [s]; the new ``t0`` is the first kept time.

        Sample k is kept when ``start_s <= t0 + k/fs < stop_s`` up to 1e-9 of a sample,
        so that boundaries given as exact multiples of the period are not lost to rounding.
        """
        first = 0
        last = self.n_samples
        if start_s is not None:
            first = max(0, math.ceil((float(start_s) - self.t0) * self.fs - 1e-9))
        if stop_s is not None:
            last = min(self.n_samples, math.ceil((float(stop_s) - self.t0) * self.fs - 1e-9))
        if last <= first:
            raise RecordingError(
                f"time window [{start_s}, {stop_s}) s holds no sample of {self.name!r} "
                f"(t0 = {self.t0} s, duration {self.duration_s} s)"
            )
        return self.samples(first, last)

    def samples(self, first: int, last: int) -> Recording:
        """Samples ``first <= k < last`` (indices into this Recording)."""
        if not 0 <= first < last <= self.n_samples:
            raise RecordingError(f"sample range [{first}, {last}) is outside 0..{self.n_samples}")
        return self.replace(data=self.data[:, first:last], t0=self.t0 + first / self.fs)

    def replace(self, **changes: Any) -> Recording:
        """Copy with fields changed (validated again)."""
        return replace(self, **changes)

    def with_data(self, data: ArrayLike, *, fs: float | None = None) -> Recording:
        """Same channels with new samples (and optionally a new rate [Hz])."""
        return self.replace(data=data, fs=self.fs if fs is None else fs)

    def summary(self) -> dict[str, Any]:
        """Plain-data description used by ``myodrive info --json``."""
        return {
            "name": self.name,
            "fs": self.fs,
            "n_samples": self.n_samples,
            "duration_s": self.duration_s,
            "channels": [
                {"label": label, "unit": unit, "nan_count": count}
                for label, unit, count in zip(self.labels, self.units, self.nan_counts, strict=True)
            ],
        }


def stack(recordings: Sequence[Recording], name: str | None = None) -> Recording:
    """Join the channels of recordings that share rate, start and length.

    Raises
    ------
    SamplingRateError
        When the rates differ: resample explicitly first.
    LengthMismatchError
        When the lengths or start times differ.
    """
    if not recordings:
        raise RecordingError("stack needs at least one recording")
    first = recordings[0]
    for other in recordings[1:]:
        if other.fs != first.fs:
            raise SamplingRateError(
                f"cannot stack {first.name!r} at {first.fs} Hz with {other.name!r} at "
                f"{other.fs} Hz; resample one of them explicitly"
            )
        if other.n_samples != first.n_samples or other.t0 != first.t0:
            raise LengthMismatchError(
                f"cannot stack {first.name!r} ({first.n_samples} samples from "
                f"{first.t0} s) with {other.name!r} ({other.n_samples} samples from "
                f"{other.t0} s)"
            )
    metadata: dict[str, Any] = {}
    for rec in recordings:
        metadata.update(rec.metadata)
    return Recording(
        data=np.vstack([rec.data for rec in recordings]),
        fs=first.fs,
        labels=tuple(label for rec in recordings for label in rec.labels),
        units=tuple(unit for rec in recordings for unit in rec.units),
        t0=first.t0,
        name=name or first.name,
        metadata=metadata,
        missing_allowed=any(rec.missing_allowed for rec in recordings),
    )
