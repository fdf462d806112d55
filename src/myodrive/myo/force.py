"""EMG-to-force (Fleischer et al. 2006, after Lloyd & Besier 2003):
``F(s) = (exp(A s / s_max) - 1) / (exp(A) - 1) * f_max``.

A sets the curvature (A -> 0 is linear, A > 0 convex, A < 0 concave), f_max [N] the force
at s = s_max. Evaluated without cancellation for small |A| and without overflow for large
|A|. The law exists once, as compiled scalar functions (:func:`unit_force`, :func:`force`,
:func:`inverse_force`) that the controllers' ticks call, and their ufunc (:func:`shape`)
over arrays of samples and muscles.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import ArrayLike

from myodrive.errors import ParameterError
from myodrive.recording import FloatArray

A_BOUNDS = (-8.0, 8.0)
F_MAX_BOUNDS_N = (0.0, 20_000.0)
_SMALL = 1e-6


@numba.njit(cache=True, error_model="numpy")
def unit_force(x, A):
    """``(exp(A x) - 1) / (exp(A) - 1)`` for one activation ``x`` = s / s_max [1].

    For |A| < 1e-6 the series ``x + A x (x - 1) / 2`` (exact to O(A^2)); for A > 0 the form
    ``exp(A (x - 1)) (1 - exp(-A x)) / (1 - exp(-A))``, which cannot overflow."""
    if abs(A) < _SMALL:
        return x + A * x * (x - 1.0) / 2.0
    if A > 0.0:
        return math.exp(A * (x - 1.0)) * (-math.expm1(-A * x)) / (-math.expm1(-A))
    return math.expm1(A * x) / math.expm1(A)


@numba.njit(cache=True, error_model="numpy")
def force(s, s_max, A, f_max):
    """Muscle force [N] at envelope ``s`` (EMG unit) of one muscle: ``f_max`` [N] x
    :func:`unit_force` (s / s_max, A); compiled, for the controllers' ticks."""
    return f_max * unit_force(s / s_max, A)


@numba.njit(cache=True, error_model="numpy")
def inverse_force(f, A, f_max):
    """Activation [fraction of s_max] that makes force ``f`` [N], clipped to [0, 1]: the
    inverse of :func:`force` (the series' inverse to O(A^2) for |A| < 1e-6)."""
    y = min(max(f / f_max, 0.0), 1.0)
    if abs(A) < _SMALL:
        return y - A * y * (y - 1.0) / 2.0
    return math.log1p(y * math.expm1(A)) / A


_unit_force = numba.vectorize(["float64(float64, float64)"], cache=True)(unit_force.py_func)


def shape(x: ArrayLike, A: ArrayLike) -> FloatArray:
    """:func:`unit_force` over arrays (broadcast): the same compiled law, element by element."""
    return np.asarray(_unit_force(np.asarray(x, dtype=np.float64), np.asarray(A, dtype=np.float64)))


def emg_to_force(s: ArrayLike, s_max: ArrayLike, A: ArrayLike, f_max: ArrayLike) -> FloatArray:
    """Muscle force [N] from the envelope ``s`` (EMG unit) with the muscle's ``s_max``
    (same unit), curvature ``A`` and ``f_max`` [N]; arrays broadcast (muscles on the first
    axis, samples on the last).

    Raises
    ------
    ParameterError
        s_max not > 0, or A / f_max outside their bounds, or non-finite inputs.
    """
    s_arr = np.asarray(s, dtype=np.float64)
    s_max_arr = np.asarray(s_max, dtype=np.float64)
    a = np.asarray(A, dtype=np.float64)
    f = np.asarray(f_max, dtype=np.float64)
    for name, value in (("s", s_arr), ("s_max", s_max_arr), ("A", a), ("f_max", f)):
        if not np.isfinite(value).all():
            raise ParameterError(f"{name} holds NaN or inf")
    if np.any(s_max_arr <= 0):
        raise ParameterError("s_max must be > 0")
    if np.any((a < A_BOUNDS[0]) | (a > A_BOUNDS[1])):
        raise ParameterError(f"A must lie in {A_BOUNDS}")
    if np.any((f < F_MAX_BOUNDS_N[0]) | (f > F_MAX_BOUNDS_N[1])):
        raise ParameterError(f"f_max must lie in {F_MAX_BOUNDS_N} N")
    return np.asarray(f * shape(s_arr / s_max_arr, a))
