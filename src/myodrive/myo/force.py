"""EMG-to-force (Fleischer et al. 2006, after Lloyd & Besier 2003):
``F(s) = (exp(A s / s_max) - 1) / (exp(A) - 1) * f_max``.

A sets the curvature (A -> 0 is linear, A > 0 convex, A < 0 concave), f_max [N] the force
at s = s_max. Evaluated without cancellation for small |A| and without overflow for large
|A|, vectorised over samples and muscles.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from myodrive.errors import ParameterError
from myodrive.recording import FloatArray

A_BOUNDS = (-8.0, 8.0)
F_MAX_BOUNDS_N = (0.0, 20_000.0)
_SMALL = 1e-6


def shape(x: ArrayLike, A: ArrayLike) -> FloatArray:
    """``(exp(A x) - 1) / (exp(A) - 1)`` for activation ``x`` = s / s_max (dimensionless).

    For |A| < 1e-6 the series ``x + A x (x - 1) / 2`` (exact to O(A^2)); for A > 0 the form
    ``exp(A (x - 1)) (1 - exp(-A x)) / (1 - exp(-A))``, which cannot overflow.
    """
    xs = np.asarray(x, dtype=np.float64)
    a = np.asarray(A, dtype=np.float64)
    a_b = np.broadcast_to(a, np.broadcast(xs, a).shape)
    x_b = np.broadcast_to(xs, a_b.shape)
    out = np.empty(a_b.shape)
    small = np.abs(a_b) < _SMALL
    positive = a_b >= _SMALL
    negative = a_b <= -_SMALL
    out[small] = x_b[small] + a_b[small] * x_b[small] * (x_b[small] - 1.0) / 2.0
    ap, xp = a_b[positive], x_b[positive]
    out[positive] = np.exp(ap * (xp - 1.0)) * (-np.expm1(-ap * xp)) / (-np.expm1(-ap))
    an, xn = a_b[negative], x_b[negative]
    out[negative] = np.expm1(an * xn) / np.expm1(an)
    return out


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
