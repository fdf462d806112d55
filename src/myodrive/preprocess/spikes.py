"""Threshold spike detection (times, peak, area) with a causal state machine, and the
spike gate that removes sub-threshold crosstalk.

A spike starts at the first sample whose detection value ``v`` reaches ``threshold``
(``v = x``, ``-x`` or ``|x|`` by ``polarity``). It stays open while ``v`` returns to at
least ``release * threshold`` within ``min_gap_s`` (so the two phases of a biphasic action
potential make one spike) and closes once ``v`` has stayed below that for ``min_gap_s``.
Per spike: onset and offset (one past the last supra-release sample) indices, the peak
(largest ``v``) and its index, and the area ``sum |x| / fs`` from onset to offset
[channel unit x s]. The same compiled kernel runs the batch and the streaming forms, so
they agree exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numba
import numpy as np
from pydantic import Field

from myodrive.errors import ParameterError
from myodrive.preprocess.base import Step, Streamer, require_complete
from myodrive.recording import FloatArray, Recording

_POLARITY = {"positive": 0, "negative": 1, "absolute": 2}
# state columns: in_spike, onset, last_above, peak_index, peak, area, pending, below
_STATE = 8


@numba.njit(cache=True)
def _detect_kernel(x, start, fs, threshold, release, gap, polarity, state, mask):  # type: ignore[no-untyped-def]
    n_channels, n = x.shape
    events = np.empty((n_channels * (n // 2 + 2), 6))
    count = 0
    for c in range(n_channels):
        for k in range(n):
            raw = x[c, k]
            v = raw if polarity == 0 else (-raw if polarity == 1 else abs(raw))
            index = start + k
            if state[c, 0] == 0.0:
                if v >= threshold:
                    state[c, 0] = 1.0
                    state[c, 1] = index
                    state[c, 2] = index
                    state[c, 3] = index
                    state[c, 4] = v
                    state[c, 5] = abs(raw) / fs
                    state[c, 6] = 0.0
                    state[c, 7] = 0.0
            elif v >= release * threshold:
                state[c, 2] = index
                state[c, 5] += state[c, 6] + abs(raw) / fs
                state[c, 6] = 0.0
                state[c, 7] = 0.0
                if v > state[c, 4]:
                    state[c, 3] = index
                    state[c, 4] = v
            else:
                state[c, 6] += abs(raw) / fs
                state[c, 7] += 1.0
                if state[c, 7] >= gap:
                    events[count, 0] = c
                    events[count, 1] = state[c, 1]
                    events[count, 2] = state[c, 2] + 1
                    events[count, 3] = state[c, 3]
                    events[count, 4] = state[c, 4]
                    events[count, 5] = state[c, 5]
                    count += 1
                    state[c, 0] = 0.0
            mask[c, k] = state[c, 0] != 0.0
    return events[:count]


@dataclass(frozen=True)
class Spikes:
    """Detected spikes of one recording, one row per spike, sorted by channel then time.

    Attributes
    ----------
    channel
        Channel index of each spike.
    onset, offset, peak_index
        Sample indices (offset exclusive).
    times_s
        Peak times [s].
    peaks
        Peak detection value [channel unit].
    areas
        ``sum |x| / fs`` over onset..offset [channel unit x s].
    """

    channel: np.ndarray
    onset: np.ndarray
    offset: np.ndarray
    peak_index: np.ndarray
    times_s: FloatArray
    peaks: FloatArray
    areas: FloatArray

    def __len__(self) -> int:
        return int(self.channel.size)

    @classmethod
    def from_events(cls, events: FloatArray, fs: float, t0: float) -> Spikes:
        """Build from kernel rows (channel, onset, offset, peak index, peak, area)."""
        rows = (
            events[np.lexsort((events[:, 1], events[:, 0]))]
            if len(events)
            else events.reshape(0, 6)
        )
        peak_index = rows[:, 3].astype(np.int64)
        return cls(
            channel=rows[:, 0].astype(np.int64),
            onset=rows[:, 1].astype(np.int64),
            offset=rows[:, 2].astype(np.int64),
            peak_index=peak_index,
            times_s=t0 + peak_index / fs,
            peaks=rows[:, 4].copy(),
            areas=rows[:, 5].copy(),
        )


class SpikeDetector(Streamer):
    """Streaming spike detector; spikes are reported when they close (see module doc)."""

    def __init__(
        self,
        fs: float,
        n_channels: int,
        threshold: float,
        release: float = 0.5,
        min_gap_s: float = 5e-4,
        polarity: str = "absolute",
        t0: float = 0.0,
    ) -> None:
        super().__init__(fs, n_channels)
        if not np.isfinite(threshold) or threshold <= 0:
            raise ParameterError(f"spike threshold must be finite and > 0, got {threshold}")
        if not 0 < release <= 1:
            raise ParameterError(f"release must lie in (0, 1], got {release}")
        if polarity not in _POLARITY:
            raise ParameterError(f"polarity must be one of {sorted(_POLARITY)}, got {polarity!r}")
        self.threshold, self.release, self.t0 = float(threshold), float(release), float(t0)
        if not np.isfinite(min_gap_s) or min_gap_s <= 0:
            raise ParameterError(f"min_gap_s must be finite and > 0 s, got {min_gap_s}")
        self.gap = max(1, round(min(min_gap_s * fs, 2.0**62)))
        self.polarity = _POLARITY[polarity]
        self.state = np.zeros((n_channels, _STATE))
        self.n_seen = 0
        self.events: list[FloatArray] = []

    def _process(self, block: FloatArray) -> FloatArray:
        mask = np.zeros(block.shape, dtype=np.bool_)
        found = _detect_kernel(
            np.ascontiguousarray(block),
            self.n_seen,
            self.fs_in,
            self.threshold,
            self.release,
            self.gap,
            self.polarity,
            self.state,
            mask,
        )
        self.n_seen += block.shape[1]
        self.events.append(found)
        return np.where(mask, block, 0.0)

    def spikes(self, include_open: bool = True) -> Spikes:
        """Spikes closed so far, and the one still open at the end if ``include_open``."""
        rows = list(self.events)
        if include_open:
            for c in np.flatnonzero(self.state[:, 0] != 0.0):
                s = self.state[c]
                rows.append(np.array([[c, s[1], s[2] + 1, s[3], s[4], s[5]]]))
        events = np.vstack(rows) if rows else np.empty((0, 6))
        return Spikes.from_events(events, self.fs_in, self.t0)


def detect_spikes(
    rec: Recording,
    threshold: float,
    *,
    release: float = 0.5,
    min_gap_s: float = 5e-4,
    polarity: Literal["positive", "negative", "absolute"] = "absolute",
) -> Spikes:
    """Detect spikes in every channel of ``rec`` (see the module documentation).

    Parameters
    ----------
    threshold
        Detection threshold [channel unit], > 0; set it above the crosstalk and noise.
    release
        Fraction of the threshold below which a spike may close (hysteresis).
    min_gap_s
        Time [s] below ``release * threshold`` that closes a spike.
    polarity
        Detect on ``x``, ``-x`` or ``|x|``.
    """
    require_complete(rec, "spike detection")
    detector = SpikeDetector(
        rec.fs, rec.n_channels, threshold, release, min_gap_s, polarity, rec.t0
    )
    detector.process(rec.data)
    return detector.spikes()


class SpikeGate(Step):
    """Crosstalk removal: keep samples while the detector is inside a spike, zero others.

    A sample is kept from a spike's onset until ``min_gap_s`` after its last
    supra-release sample. The gate is causal, so its offline and streaming forms agree.
    """

    kind: Literal["spike_gate"] = "spike_gate"
    threshold: float = Field(gt=0)
    release: float = Field(default=0.5, gt=0, le=1)
    min_gap_s: float = Field(default=5e-4, gt=0)
    polarity: Literal["positive", "negative", "absolute"] = "absolute"

    def _offline(self, rec: Recording) -> Recording:
        return self.causal(rec)

    def streamer(self, fs: float, n_channels: int) -> Streamer:
        return SpikeDetector(
            fs, n_channels, self.threshold, self.release, self.min_gap_s, self.polarity
        )
