"""Filter responses against their specifications, measured on real sinusoids."""

import math

import numpy as np
import pytest

from myodrive.errors import NonFiniteDataError, ParameterError
from myodrive.preprocess import (
    Bandpass,
    Envelope,
    Lowpass,
    LowpassSpec,
    Notch,
    OffsetRemoval,
    butter_sos,
    lowpass_from_edges,
    sos_gain_db,
)
from myodrive.recording import Recording

SLOW = math.sqrt(20.0)
FS_EMG = 10_000.0 / SLOW  # 2236.07 Hz
FS_ANGLE = 250.0 / SLOW  # 55.90 Hz


def sine(freq, fs, seconds, amplitude=1.0, phase=0.0):
    t = np.arange(round(seconds * fs)) / fs
    return Recording(amplitude * np.sin(2 * np.pi * freq * t + phase), fs, ("x",))


def steady_gain(step, freq, fs, mode, seconds=None):
    """Output / input amplitude of a sine, measured away from the start-up transient."""
    seconds = seconds or max(40.0 / freq, 4.0)
    rec = sine(freq, fs, seconds)
    out = step.offline(rec) if mode == "offline" else step.causal(rec)
    n = rec.n_samples
    middle = slice(n // 3, 2 * n // 3) if mode == "offline" else slice(n // 2, n)
    return np.sqrt(2.0) * out.data[0, middle].std()


@pytest.mark.parametrize("mode", ["offline", "causal"])
@pytest.mark.parametrize(
    ("fs", "pass_hz", "stop_hz"), [(FS_EMG, 224.0, 279.5), (FS_ANGLE, 5.59, 8.94)]
)
def test_paper_lowpass_meets_its_specification(mode, fs, pass_hz, stop_hz):
    step = LowpassSpec(pass_hz=pass_hz, stop_hz=stop_hz, ripple_db=1.0, attenuation_db=40.0)
    passband = 20 * np.log10(steady_gain(step, pass_hz, fs, mode))
    stopband = 20 * np.log10(steady_gain(step, stop_hz, fs, mode))
    assert -1.0 - 0.02 <= passband <= 0.02
    assert stopband <= -40.0 + 0.1
    sos, order = step.design(fs, zero_phase=mode == "offline")
    gains = sos_gain_db(sos, np.array([pass_hz, stop_hz]), fs, zero_phase=mode == "offline")
    assert gains[0] >= -1.0 - 1e-9 and gains[1] <= -40.0 + 1e-9
    assert order >= 1


def test_spec_order_is_the_minimum():
    _, order = lowpass_from_edges(224.0, 279.5, FS_EMG, ripple_db=1.0, attenuation_db=40.0)
    # Butterworth through the bilinear transform: n >= log(eps_s / eps_p) / log(W_s / W_p)
    warp = np.tan(np.pi * np.array([224.0, 279.5]) / FS_EMG)
    need = np.log10((10**4.0 - 1) / (10**0.1 - 1)) / (2 * np.log10(warp[1] / warp[0]))
    assert order == math.ceil(need) == 22


@pytest.mark.parametrize("family", ["cheby1", "cheby2", "ellip"])
def test_other_families_meet_the_spec(family):
    sos, order = lowpass_from_edges(224.0, 279.5, FS_EMG, family=family)
    gains = sos_gain_db(sos, np.array([224.0, 279.5]), FS_EMG)
    assert gains[0] >= -1.0 - 1e-6 and gains[1] <= -40.0 + 1e-6
    assert order < 19


@pytest.mark.parametrize("mode", ["offline", "causal"])
def test_butterworth_is_3db_at_cutoff_in_both_forms(mode):
    gain = steady_gain(Lowpass(cutoff_hz=2.0, order=2), 2.0, 1000.0, mode, seconds=30)
    assert gain == pytest.approx(1 / np.sqrt(2), abs=0.005)


@pytest.mark.parametrize("mode", ["offline", "causal"])
def test_bandpass_edges_and_centre(mode):
    step = Bandpass(low_hz=20.0, high_hz=450.0, order=4)
    assert steady_gain(step, 20.0, 2000.0, mode) == pytest.approx(1 / np.sqrt(2), abs=0.01)
    assert steady_gain(step, 450.0, 2000.0, mode) == pytest.approx(1 / np.sqrt(2), abs=0.01)
    assert steady_gain(step, 95.0, 2000.0, mode) == pytest.approx(1.0, abs=0.01)
    assert steady_gain(step, 2.0, 2000.0, mode, seconds=20) < 1e-3


@pytest.mark.parametrize("base", [50.0, 60.0])
def test_notch_removes_mains_and_harmonics_only(base):
    step = Notch(base_hz=base)
    for k in (1, 2, 3):
        assert steady_gain(step, k * base, 1000.0, "causal", seconds=4) < 10 ** (-30 / 20)
    assert steady_gain(step, 1.5 * base, 1000.0, "offline") == pytest.approx(1.0, abs=0.01)
    with pytest.raises(ParameterError):
        Notch(base_hz=50.0, n_harmonics=20).offline(sine(10, 1000.0, 1))


@pytest.mark.parametrize("mode", ["offline", "causal"])
def test_envelope_of_amplitude_modulated_sine(mode):
    """|a(t) sin(2 pi 100 t)| low-passed at 2 Hz is mean|sin| x a(t),
    a(t) = 1 + 0.5 sin(2 pi 0.2 t);
    the causal form lags by the Butterworth phase at 0.2 Hz."""
    fs, fm, m = 2000.0, 0.2, 0.5
    t = np.arange(round(40 * fs)) / fs
    rec = Recording((1 + m * np.sin(2 * np.pi * fm * t)) * np.sin(2 * np.pi * 100 * t), fs, ("x",))
    step = Envelope(cutoff_hz=2.0, order=2)
    out = (step.offline(rec) if mode == "offline" else step.causal(rec)).data[0]
    if mode == "offline":
        gain, phase = 1.0, 0.0
    else:
        from scipy import signal

        _, h = signal.sosfreqz(butter_sos(2, 2.0, fs, "low"), worN=[fm], fs=fs)
        gain, phase = abs(h[0]), np.angle(h[0])
    # mean of |sin| over one sampled carrier period (2/pi in the continuous limit)
    rectified_mean = np.abs(np.sin(2 * np.pi * 100 * t[:20])).mean()
    assert rectified_mean == pytest.approx(2 / np.pi, rel=0.01)
    expected = rectified_mean * (1 + m * gain * np.sin(2 * np.pi * fm * t + phase))
    keep = slice(round(10 * fs), round(30 * fs))
    assert np.abs(out[keep] - expected[keep]).max() < 0.001


def test_offset_removal_offline_and_baseline():
    rec = Recording(
        np.vstack([np.full(1000, 3.0), np.r_[np.zeros(500), np.ones(500)]]), 100.0, ("a", "b")
    )
    out = OffsetRemoval().offline(rec)
    assert np.abs(out.data.mean(axis=1)).max() < 1e-12
    baseline = OffsetRemoval(baseline_s=4.0).offline(rec)
    assert baseline.data[1, 0] == 0.0 and baseline.data[1, -1] == 1.0
    causal = OffsetRemoval().causal(rec)
    assert causal.data[1, 999] == pytest.approx(1 - 0.5)  # running mean after 1000 samples


def test_filters_refuse_missing_samples_and_bad_parameters():
    data = np.ones((1, 100))
    data[0, 5] = np.nan
    rec = Recording(data, 100.0, ("a",), missing_allowed=True)
    with pytest.raises(NonFiniteDataError, match="missing"):
        Lowpass(cutoff_hz=5).offline(rec)
    with pytest.raises(ParameterError):
        Lowpass(cutoff_hz=60).offline(Recording(np.ones((1, 100)), 100.0, ("a",)))
    with pytest.raises(ParameterError):
        lowpass_from_edges(300.0, 200.0, 1000.0)
    with pytest.raises(ParameterError, match="greater than 0"):
        Lowpass(cutoff_hz=-1)
