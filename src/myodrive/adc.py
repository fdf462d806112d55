"""Analog-to-digital conversion shared by the simulated sensors of every plant."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, error_model="numpy")
def quantise(value: float, step: float, low: float, high: float) -> float:
    """ADC reading: nearest multiple of ``step``, clipped to [low, high] (same units)."""
    reading = round(value / step) * step
    return min(max(reading, low), high)


@numba.njit(cache=True, error_model="numpy")
def quantise_all(values: np.ndarray, step: float, low: float, high: float) -> np.ndarray:
    """:func:`quantise` of every element of a 1-D array (a recorded channel)."""
    out = np.empty(values.shape[0])
    for i in range(values.shape[0]):
        out[i] = quantise(values[i], step, low, high)
    return out
