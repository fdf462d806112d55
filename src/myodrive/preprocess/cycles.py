"""Cycle detection on a periodic signal and trimming to a whole number of cycles, so that
data can be played repeatedly (the insect paper plays 7 steps twice) without a jump."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field

from myodrive.errors import NotStreamableError, ParameterError
from myodrive.preprocess.base import Step, Streamer
from myodrive.recording import FloatArray, Recording


def cycle_starts(x: FloatArray, level: float | None = None, hysteresis: float = 0.1) -> np.ndarray:
    """Indices where ``x`` rises through ``level`` after having been below it.

    A Schmitt trigger: the detector arms when ``x < level - h`` and fires at the first
    following sample with ``x >= level``, with ``h = hysteresis * (p95 - p5)`` of ``x``
    so noise near the level gives no extra cycles. ``level`` defaults to the midpoint
    of the 5th and 95th percentiles.
    """
    values = np.asarray(x, dtype=np.float64)
    if values.ndim != 1 or values.size < 3 or not np.isfinite(values).all():
        raise ParameterError("cycle detection needs a finite 1-D signal of >= 3 samples")
    if not 0 <= hysteresis < 0.5:
        raise ParameterError(f"hysteresis must lie in [0, 0.5), got {hysteresis}")
    low, high = np.percentile(values, [5, 95])
    if high <= low:
        raise ParameterError("the signal is flat: no cycles to detect")
    mid = (low + high) / 2 if level is None else float(level)
    arm_below = mid - hysteresis * (high - low)
    starts = []
    armed = False
    for k, value in enumerate(values):
        if value < arm_below:
            armed = True
        elif armed and value >= mid:
            starts.append(k)
            armed = False
    return np.asarray(starts, dtype=np.int64)


@dataclass(frozen=True)
class CycleWindow:
    """A window holding a whole number of cycles.

    Attributes
    ----------
    start_s, stop_s
        Window [s], ``start_s`` inclusive, ``stop_s`` exclusive.
    n_cycles
        Number of whole cycles in the window.
    periods_s
        Duration of each cycle [s].
    """

    start_s: float
    stop_s: float
    n_cycles: int
    periods_s: tuple[float, ...]


def cycle_window(
    rec: Recording,
    channel: str,
    n_cycles: int | None = None,
    level: float | None = None,
    hysteresis: float = 0.1,
    first_cycle: int = 0,
) -> CycleWindow:
    """The window of ``n_cycles`` whole cycles of ``channel`` (all available if None)."""
    starts = cycle_starts(rec.channel(channel), level, hysteresis)
    available = len(starts) - 1 - first_cycle
    if available < 1:
        raise ParameterError(
            f"{rec.name!r}/{channel}: {len(starts)} cycle starts found, no whole cycle "
            f"from cycle {first_cycle}"
        )
    count = available if n_cycles is None else int(n_cycles)
    if not 1 <= count <= available:
        raise ParameterError(f"{count} cycles asked, {available} whole cycles available")
    chosen = starts[first_cycle : first_cycle + count + 1]
    times = rec.t0 + chosen / rec.fs
    return CycleWindow(
        start_s=float(times[0]),
        stop_s=float(times[-1]),
        n_cycles=count,
        periods_s=tuple(float(p) for p in np.diff(times)),
    )


class TrimCycles(Step):
    """Keep a whole number of cycles of the periodic channel ``channel``.

    Offline only: where the last cycle ends is known only once it has been seen. Apply
    the same window to recordings at other rates with :func:`cycle_window` and
    :meth:`Recording.between`.
    """

    kind: Literal["trim_cycles"] = "trim_cycles"
    channel: str
    n_cycles: int | None = Field(default=None, ge=1)
    level: float | None = None
    hysteresis: float = Field(default=0.1, ge=0, lt=0.5)
    first_cycle: int = Field(default=0, ge=0)

    def _offline(self, rec: Recording) -> Recording:
        window = cycle_window(
            rec, self.channel, self.n_cycles, self.level, self.hysteresis, self.first_cycle
        )
        trimmed = rec.between(window.start_s, window.stop_s)
        return trimmed.replace(
            metadata={
                **rec.metadata,
                "cycles": window.n_cycles,
                "cycle_periods_s": list(window.periods_s),
            }
        )

    def causal(self, rec: Recording) -> Recording:
        raise NotStreamableError("trim_cycles needs the whole signal and has no causal form")

    def streamer(self, fs: float, n_channels: int) -> Streamer:
        raise NotStreamableError("trim_cycles needs the whole signal and has no causal form")
