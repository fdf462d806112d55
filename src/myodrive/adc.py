"""Analog-to-digital conversion shared by the simulated sensors of every plant."""

from __future__ import annotations

import numba


@numba.njit(cache=True, error_model="numpy")
def quantise(value: float, step: float, low: float, high: float) -> float:
    """ADC reading: nearest multiple of ``step``, clipped to [low, high] (same units)."""
    reading = round(value / step) * step
    return min(max(reading, low), high)
