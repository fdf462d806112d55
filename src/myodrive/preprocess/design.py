"""Filter design from specifications in Hz, as second-order sections (scipy.signal).

Design is kept apart from filtering. For offline zero-phase use (forward-backward
filtering) the magnitude response is squared, so the designs here take a ``zero_phase``
flag that makes the *combined* response meet the specification: Butterworth cut-offs are
moved so the -3 dB point stays where it was asked (Winter, *Biomechanics and Motor Control
of Human Movement*, 4th ed., 2009, sec. 3.4.4.3), and ripple and attenuation
specifications are halved in dB.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Literal

import numpy as np
from scipy import signal

from myodrive.errors import ParameterError
from myodrive.recording import FloatArray, check_sampling_rate

FilterFamily = Literal["butter", "cheby1", "cheby2", "ellip"]
MAX_ORDER = 40
"""Highest filter order designed (a specification needing more is refused)."""
MAX_NOTCHES = 200
"""Most notches in one cascade."""


def _designed(what: str, function: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """Run a scipy design function; numerical failure becomes a ParameterError."""
    try:
        with np.errstate(all="ignore"):
            result = function(*args, **kwargs)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        raise ParameterError(f"{what}: the design fails numerically ({exc})") from exc
    parts = result if isinstance(result, tuple) else (result,)
    if not all(np.isfinite(np.asarray(part, dtype=np.float64)).all() for part in parts):
        raise ParameterError(
            f"{what}: the design is not finite; the frequencies are too extreme for the rate"
        )
    return result


def _check_band(frequency_hz: float, fs: float, what: str) -> float:
    value = float(frequency_hz)
    if not math.isfinite(value) or not 0.0 < value < fs / 2.0:
        raise ParameterError(f"{what} = {value} Hz must lie in (0, {fs / 2} Hz) at fs = {fs} Hz")
    return value


def zero_phase_cutoff(cutoff_hz: float, fs: float, order: int, btype: str = "low") -> float:
    """Cut-off [Hz] to design with so that forward-backward filtering is -3 dB at ``cutoff_hz``.

    For a digital Butterworth filter of order n designed at f_d (bilinear transform),
    ``|H(f)|^2 = 1 / (1 + (tan(pi f / fs) / tan(pi f_d / fs))^(±2n))``. Filtering twice
    squares this; solving ``|H(f_c)|^4 = 1/2`` gives
    ``tan(pi f_d / fs) = tan(pi f_c / fs) / (sqrt(2) - 1)^(±1 / (2n))``.
    """
    fs = check_sampling_rate(fs)
    _check_band(cutoff_hz, fs, "cut-off")
    correction = (math.sqrt(2.0) - 1.0) ** (1.0 / (2.0 * order))
    warped = math.tan(math.pi * cutoff_hz / fs)
    warped = warped / correction if btype == "low" else warped * correction
    designed = math.atan(warped) * fs / math.pi
    return _check_band(designed, fs, "corrected cut-off")


def butter_sos(
    order: int,
    cutoff_hz: float | tuple[float, float],
    fs: float,
    btype: str,
    *,
    zero_phase: bool = False,
) -> FloatArray:
    """Butterworth filter as SOS: ``btype`` "low" or "high" (one edge) or "bandpass".

    A band-pass is built as a high-pass and a low-pass of ``order`` each in cascade. With
    ``zero_phase`` each cut-off is corrected (:func:`zero_phase_cutoff`) so that the
    forward-backward response is -3 dB at the requested edges.
    """
    fs = check_sampling_rate(fs)
    if int(order) != order or not 1 <= order <= 40:
        raise ParameterError(f"filter order must be an integer in 1..40, got {order}")
    if isinstance(cutoff_hz, tuple):
        low = _check_band(cutoff_hz[0], fs, "low edge")
        high = _check_band(cutoff_hz[1], fs, "high edge")
        if not low < high:
            raise ParameterError(f"band edges must increase, got {low} and {high} Hz")
        if btype != "bandpass":
            raise ParameterError(f"two edges need btype 'bandpass', got {btype!r}")
        # A cascade of a high-pass and a low-pass, each corrected exactly for zero-phase
        # use; for a band wider than about a decade each edge is then -3 dB.
        return np.vstack(
            [
                butter_sos(order, low, fs, "high", zero_phase=zero_phase),
                butter_sos(order, high, fs, "low", zero_phase=zero_phase),
            ]
        )
    wn = _check_band(cutoff_hz, fs, "cut-off")
    if btype not in ("low", "high"):
        raise ParameterError(f"one edge needs btype 'low' or 'high', got {btype!r}")
    if zero_phase:
        wn = zero_phase_cutoff(wn, fs, order, btype)
    what = f"order-{order} {btype}-pass at {wn} Hz, fs = {fs} Hz"
    sos = _designed(what, signal.butter, int(order), wn, btype=btype, fs=fs, output="sos")
    return np.asarray(sos)


def lowpass_from_edges(
    pass_hz: float,
    stop_hz: float,
    fs: float,
    *,
    ripple_db: float = 1.0,
    attenuation_db: float = 40.0,
    family: FilterFamily = "butter",
    zero_phase: bool = False,
) -> tuple[FloatArray, int]:
    """Low-pass of the lowest order meeting a passband/stopband specification.

    Parameters
    ----------
    pass_hz, stop_hz
        Passband and stopband edges [Hz], ``pass_hz < stop_hz < fs/2``.
    fs
        Sampling rate [Hz].
    ripple_db
        Largest loss allowed in the passband [dB].
    attenuation_db
        Smallest attenuation required in the stopband [dB].
    family
        Butterworth, Chebyshev I/II or elliptic (scipy's ``*ord`` functions pick the order).
    zero_phase
        Design for forward-backward filtering: both dB figures are halved, so the squared
        response meets the specification.

    Returns
    -------
    (sos, order)
    """
    fs = check_sampling_rate(fs)
    wp = _check_band(pass_hz, fs, "passband edge")
    ws = _check_band(stop_hz, fs, "stopband edge")
    if not wp < ws:
        raise ParameterError(f"passband edge {wp} Hz must lie below stopband edge {ws} Hz")
    if not 0 < ripple_db < attenuation_db:
        raise ParameterError(
            f"need 0 < ripple ({ripple_db} dB) < attenuation ({attenuation_db} dB)"
        )
    gpass, gstop = (
        (ripple_db / 2, attenuation_db / 2) if zero_phase else (ripple_db, attenuation_db)
    )
    orders = {
        "butter": signal.buttord,
        "cheby1": signal.cheb1ord,
        "cheby2": signal.cheb2ord,
        "ellip": signal.ellipord,
    }
    if family not in orders:
        raise ParameterError(f"unknown filter family {family!r}; use one of {sorted(orders)}")
    what = f"{family} low-pass {wp}..{ws} Hz at fs = {fs} Hz"
    order, wn = _designed(what, orders[family], wp, ws, gpass, gstop, fs=fs)
    if not 1 <= order <= MAX_ORDER:
        raise ParameterError(
            f"{what}: the specification needs order {order}, more than {MAX_ORDER}; widen "
            "the transition band or relax the ripple and attenuation"
        )
    if family == "butter":
        sos = _designed(what, signal.butter, order, wn, btype="low", fs=fs, output="sos")
    elif family == "cheby1":
        sos = _designed(what, signal.cheby1, order, gpass, wn, btype="low", fs=fs, output="sos")
    elif family == "cheby2":
        sos = _designed(what, signal.cheby2, order, gstop, wn, btype="low", fs=fs, output="sos")
    else:
        sos = _designed(
            what, signal.ellip, order, gpass, gstop, wn, btype="low", fs=fs, output="sos"
        )
    return np.asarray(sos), int(order)


def notch_sos(
    fs: float, base_hz: float = 50.0, n_harmonics: int | None = None, quality: float = 30.0
) -> FloatArray:
    """Cascade of IIR notches at ``base_hz`` and its harmonics below Nyquist.

    Parameters
    ----------
    fs
        Sampling rate [Hz].
    base_hz
        Mains frequency [Hz], 50 or 60 in practice.
    n_harmonics
        Number of notches (1 = the fundamental only); None = every harmonic below fs/2
        (at most :data:`MAX_NOTCHES`).
    quality
        Quality factor of each notch: -3 dB width = frequency / quality [Hz].
    """
    fs = check_sampling_rate(fs)
    _check_band(base_hz, fs, "notch frequency")
    if quality <= 0:
        raise ParameterError(f"notch quality must be > 0, got {quality}")
    ratio = fs / 2.0 / base_hz  # may overflow to inf for extreme rates: then capped
    available = math.ceil(ratio) - 1 if math.isfinite(ratio) else MAX_NOTCHES
    limit = min(available, MAX_NOTCHES)
    count = limit if n_harmonics is None else int(n_harmonics)
    if not 1 <= count <= limit:
        raise ParameterError(
            f"{count} harmonics of {base_hz} Hz: 1..{limit} fit below fs/2 (at most {MAX_NOTCHES})"
        )
    sections = []
    for k in range(1, count + 1):
        what = f"notch at {k * base_hz} Hz, fs = {fs} Hz"
        b, a = _designed(what, signal.iirnotch, k * base_hz, quality, fs=fs)
        sections.append(_designed(what, signal.tf2sos, b, a))
    return np.vstack(sections)


def sos_gain_db(
    sos: FloatArray, frequencies_hz: FloatArray, fs: float, *, zero_phase: bool = False
) -> FloatArray:
    """Magnitude response [dB] of ``sos`` at ``frequencies_hz`` (squared when zero-phase)."""
    _, response = signal.sosfreqz(sos, worN=np.atleast_1d(frequencies_hz), fs=fs)
    gain = 20.0 * np.log10(np.maximum(np.abs(response), 1e-300))
    return np.asarray(2.0 * gain if zero_phase else gain)
