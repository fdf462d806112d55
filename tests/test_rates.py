import math
from fractions import Fraction

import numpy as np
import pytest

from myodrive.errors import ParameterError
from myodrive.preprocess import Resample, TimeScale, rational_ratio
from myodrive.recording import Recording

SLOW = math.sqrt(20.0)


def test_paper_rates_after_time_scaling():
    emg = Recording(
        np.arange(50.0).reshape(1, 50), 10_000.0, ("EMG",), ("mV",), t0=0.5, metadata={"k": 1}
    )
    angle = Recording(np.arange(5.0), 250.0, ("CTr",), ("deg",))
    step = TimeScale(length_ratio=20.0)
    slow_emg, slow_angle = step.offline(emg), step.offline(angle)
    assert slow_emg.fs == pytest.approx(2236.068, abs=1e-3)
    assert slow_angle.fs == pytest.approx(55.9017, abs=1e-4)
    # nothing else changes: samples, labels, units, metadata; times are stretched
    np.testing.assert_array_equal(slow_emg.data, emg.data)
    assert (slow_emg.labels, slow_emg.units, slow_emg.metadata) == (
        emg.labels,
        emg.units,
        emg.metadata,
    )
    assert slow_emg.t0 == pytest.approx(0.5 * SLOW)
    assert TimeScale(slow_by=SLOW).offline(emg).fs == slow_emg.fs
    with pytest.raises(ParameterError, match="exactly one"):
        TimeScale()
    with pytest.raises(ParameterError, match="exactly one"):
        TimeScale(slow_by=2.0, length_ratio=4.0)


def test_rational_ratio_of_the_paper_is_exactly_a_quarter():
    assert rational_ratio(10_000 / SLOW, 2500 / SLOW) == Fraction(1, 4)
    assert rational_ratio(1000.0, 559.0, 1000) == Fraction(559, 1000)


@pytest.mark.parametrize(
    ("fs_in", "fs_out"), [(10_000 / SLOW, 2500 / SLOW), (1000.0, 559.0), (200.0, 1000.0)]
)
def test_resampling_preserves_a_band_limited_sine(fs_in, fs_out):
    freq = 0.2 * min(fs_in, fs_out)
    t = np.arange(round(4 * fs_in)) / fs_in
    rec = Recording(np.sin(2 * np.pi * freq * t + 0.3), fs_in, ("x",), t0=0.0)
    out = Resample(fs_hz=fs_out).offline(rec)
    assert out.fs == pytest.approx(fs_out, rel=1e-12)
    expected = np.sin(2 * np.pi * freq * out.times() + 0.3)
    keep = slice(out.n_samples // 10, -out.n_samples // 10)
    assert np.abs(out.data[0, keep] - expected[keep]).max() < 2e-3
    assert out.n_samples == math.ceil(rec.n_samples * out.fs / rec.fs - 1e-9)


def test_resampling_removes_what_would_alias():
    fs_in, fs_out = 2236.068, 559.017
    t = np.arange(round(4 * fs_in)) / fs_in
    rec = Recording(np.sin(2 * np.pi * 400.0 * t), fs_in, ("x",))  # above the new Nyquist
    out = Resample(fs_hz=fs_out).offline(rec)
    assert np.abs(out.data[0, 100:-100]).max() < 0.01


def test_causal_resampling_is_the_same_sine_delayed():
    fs_in, fs_out, freq = 2000.0, 500.0, 20.0
    t = np.arange(8000) / fs_in
    rec = Recording(np.sin(2 * np.pi * freq * t), fs_in, ("x",))
    step = Resample(fs_hz=fs_out)
    out = step.causal(rec)
    delay_s = (len(step.streamer(fs_in, 1).fir) - 1) / 2 / fs_in  # up = 1
    expected = np.sin(2 * np.pi * freq * (out.times() - delay_s))
    assert np.abs(out.data[0, 200:] - expected[200:]).max() < 2e-3


def test_resample_refuses_an_unreachable_rate():
    rec = Recording(np.zeros((1, 100)), 1000.0, ("x",))
    with pytest.raises(ParameterError, match="max_denominator"):
        Resample(fs_hz=559.0, max_denominator=10, tolerance=1e-6).offline(rec)


def test_streaming_a_large_downsampling_factor_stays_bounded():
    """10 kHz -> 10 Hz: a 20,001-tap FIR; only the emitted outputs are computed."""
    import time

    from myodrive.preprocess import Resample

    stream = Resample(fs_hz=10.0).streamer(10_000.0, 8)
    data = np.random.default_rng(3).normal(size=(8, 30_000))
    started = time.monotonic()
    out = np.concatenate([stream.process(data[:, k : k + 5000]) for k in range(0, 30_000, 5000)], 1)
    assert out.shape == (8, 30) and np.isfinite(out).all()
    assert time.monotonic() - started < 30.0  # a whole-convolution streamer took minutes
