"""Linear filtering steps: band-pass, low-pass (by cut-off or by specification), notch,
and the linear envelope.

Offline forms filter forward and backward (``scipy.signal.sosfiltfilt``: zero phase, the
design corrected so the combined response meets the specification); streaming forms run
``scipy.signal.sosfilt`` with the filter state carried between chunks.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field
from scipy import signal

from myodrive.errors import ParameterError, SignalTooShortError
from myodrive.preprocess.base import Step, Streamer
from myodrive.preprocess.design import (
    FilterFamily,
    butter_sos,
    lowpass_from_edges,
    notch_sos,
)
from myodrive.recording import FloatArray, Recording


class SosStreamer(Streamer):
    """Causal IIR filter (second-order sections) with its state ``zi`` carried over.

    The state starts at zero (the filter at rest), so the first output samples show the
    filter's start-up transient, as they would on a device.
    """

    def __init__(self, sos: FloatArray, fs: float, n_channels: int, rectify: bool = False) -> None:
        super().__init__(fs, n_channels)
        self.sos = np.ascontiguousarray(sos, dtype=np.float64)
        self.rectify = rectify
        self.zi = np.zeros((self.sos.shape[0], n_channels, 2))

    def _process(self, block: FloatArray) -> FloatArray:
        data = np.abs(block) if self.rectify else block
        out, self.zi = signal.sosfilt(self.sos, data, axis=-1, zi=self.zi)
        return np.asarray(out)


def zero_phase_padding(sos: FloatArray) -> int:
    """Samples that forward-backward filtering pads each end with (scipy's default):
    3 x the number of filter taps; a recording must be longer than that."""
    taps = 2 * sos.shape[0] + 1
    taps -= min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    return int(3 * taps)


def _zero_phase(rec: Recording, sos: FloatArray, rectify: bool = False) -> Recording:
    padding = zero_phase_padding(sos)
    if rec.n_samples <= padding:
        raise SignalTooShortError(
            f"{rec.name!r} has {rec.n_samples} samples; this zero-phase filter pads "
            f"{padding} samples at each end and needs at least {padding + 1} "
            f"({(padding + 1) / rec.fs:g} s at {rec.fs:g} Hz): use a lower order, the "
            "causal form, or a longer recording"
        )
    data = np.abs(rec.data) if rectify else rec.data
    try:
        with np.errstate(all="ignore"):
            filtered = signal.sosfiltfilt(sos, data, axis=-1)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ParameterError(
            f"{rec.name!r} at {rec.fs:g} Hz: the filter's initial state cannot be computed "
            f"({exc}); its frequencies are too extreme for this rate"
        ) from exc
    return rec.with_data(filtered)


class Bandpass(Step):
    """Butterworth band-pass ``low_hz``..``high_hz`` [Hz]: a high-pass and a low-pass of
    ``order`` each in cascade (EMG practice: 20-450 Hz, order 2-4)."""

    kind: Literal["bandpass"] = "bandpass"
    low_hz: float = Field(gt=0)
    high_hz: float = Field(gt=0)
    order: int = Field(default=4, ge=1, le=8)

    def sos(self, fs: float, zero_phase: bool) -> FloatArray:
        """Second-order sections at ``fs`` [Hz]."""
        return butter_sos(
            self.order, (self.low_hz, self.high_hz), fs, "bandpass", zero_phase=zero_phase
        )

    def _offline(self, rec: Recording) -> Recording:
        return _zero_phase(rec, self.sos(rec.fs, zero_phase=True))

    def streamer(self, fs: float, n_channels: int) -> Streamer:
        return SosStreamer(self.sos(fs, zero_phase=False), fs, n_channels)


class Highpass(Step):
    """Butterworth high-pass at ``cutoff_hz`` [Hz] (-3 dB), order ``order``."""

    kind: Literal["highpass"] = "highpass"
    cutoff_hz: float = Field(gt=0)
    order: int = Field(default=2, ge=1, le=8)

    def _offline(self, rec: Recording) -> Recording:
        return _zero_phase(
            rec, butter_sos(self.order, self.cutoff_hz, rec.fs, "high", zero_phase=True)
        )

    def streamer(self, fs: float, n_channels: int) -> Streamer:
        return SosStreamer(butter_sos(self.order, self.cutoff_hz, fs, "high"), fs, n_channels)


class Lowpass(Step):
    """Butterworth low-pass at ``cutoff_hz`` [Hz] (-3 dB), order ``order``."""

    kind: Literal["lowpass"] = "lowpass"
    cutoff_hz: float = Field(gt=0)
    order: int = Field(default=2, ge=1, le=12)

    def _offline(self, rec: Recording) -> Recording:
        return _zero_phase(
            rec, butter_sos(self.order, self.cutoff_hz, rec.fs, "low", zero_phase=True)
        )

    def streamer(self, fs: float, n_channels: int) -> Streamer:
        return SosStreamer(butter_sos(self.order, self.cutoff_hz, fs, "low"), fs, n_channels)


class LowpassSpec(Step):
    """Low-pass from passband and stopband edges [Hz], the order computed from the
    allowed passband ripple and required stopband attenuation [dB].

    The insect paper's EMG filter is ``pass_hz = 224, stop_hz = 279.5`` at 2236 Hz, its
    angle filter ``pass_hz = 5.59, stop_hz = 8.94`` at 55.9 Hz; [rutter-insect] states no ripple
    or attenuation, so the defaults are 1 dB and 40 dB.
    """

    kind: Literal["lowpass_spec"] = "lowpass_spec"
    pass_hz: float = Field(gt=0)
    stop_hz: float = Field(gt=0)
    ripple_db: float = Field(default=1.0, gt=0)
    attenuation_db: float = Field(default=40.0, gt=0)
    family: FilterFamily = "butter"

    def design(self, fs: float, zero_phase: bool) -> tuple[FloatArray, int]:
        """(sos, order) at ``fs`` [Hz]."""
        return lowpass_from_edges(
            self.pass_hz,
            self.stop_hz,
            fs,
            ripple_db=self.ripple_db,
            attenuation_db=self.attenuation_db,
            family=self.family,
            zero_phase=zero_phase,
        )

    def _offline(self, rec: Recording) -> Recording:
        return _zero_phase(rec, self.design(rec.fs, zero_phase=True)[0])

    def streamer(self, fs: float, n_channels: int) -> Streamer:
        return SosStreamer(self.design(fs, zero_phase=False)[0], fs, n_channels)


class Notch(Step):
    """Notches at the mains frequency ``base_hz`` (50 or 60 Hz) and its harmonics.

    ``n_harmonics`` = None notches every harmonic below Nyquist; ``quality`` sets each
    notch's width (frequency / quality [Hz] at -3 dB).
    """

    kind: Literal["notch"] = "notch"
    base_hz: float = Field(default=50.0, gt=0)
    n_harmonics: int | None = Field(default=None, ge=1)
    quality: float = Field(default=30.0, gt=0)

    def _offline(self, rec: Recording) -> Recording:
        return _zero_phase(rec, notch_sos(rec.fs, self.base_hz, self.n_harmonics, self.quality))

    def streamer(self, fs: float, n_channels: int) -> Streamer:
        return SosStreamer(
            notch_sos(fs, self.base_hz, self.n_harmonics, self.quality), fs, n_channels
        )


class Envelope(Step):
    """Linear envelope: full-wave rectification, then a Butterworth low-pass.

    The exoskeleton paper's envelope is ``order = 2, cutoff_hz = 2`` (after offset
    correction, a separate step). Streaming: the causal filter exactly as specified.
    Offline: forward-backward with the cut-off corrected so the envelope is still
    -3 dB at ``cutoff_hz``, without the causal filter's lag.
    """

    kind: Literal["envelope"] = "envelope"
    cutoff_hz: float = Field(default=2.0, gt=0)
    order: int = Field(default=2, ge=1, le=8)

    def _offline(self, rec: Recording) -> Recording:
        sos = butter_sos(self.order, self.cutoff_hz, rec.fs, "low", zero_phase=True)
        return _zero_phase(rec, sos, rectify=True)

    def streamer(self, fs: float, n_channels: int) -> Streamer:
        return SosStreamer(
            butter_sos(self.order, self.cutoff_hz, fs, "low"), fs, n_channels, rectify=True
        )
