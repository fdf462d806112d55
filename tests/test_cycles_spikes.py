import numpy as np
import pytest

from myodrive.errors import ParameterError
from myodrive.preprocess import (
    SpikeDetector,
    SpikeGate,
    TrimCycles,
    cycle_starts,
    cycle_window,
    detect_spikes,
)
from myodrive.recording import Recording

FS_ANGLE = 250.0 / np.sqrt(20.0)


def periodic_angle(rng, period_s=13.5 / 7, seconds=17.0, noise_deg=0.5):
    t = np.arange(round(seconds * FS_ANGLE)) / FS_ANGLE
    angle = 66 + 38 * np.sin(2 * np.pi * t / period_s + 1.0) + 6 * np.sin(4 * np.pi * t / period_s)
    return Recording(angle + noise_deg * rng.standard_normal(t.size), FS_ANGLE, ("CTr",), ("deg",))


def test_cycle_detection_finds_the_period(rng):
    period = 13.5 / 7
    rec = periodic_angle(rng, period)
    starts = cycle_starts(rec.channel("CTr"))
    assert np.abs(np.diff(starts) / FS_ANGLE - period).max() < 2.5 / FS_ANGLE
    assert len(starts) in (8, 9)


def test_trim_to_whole_cycles_plays_back_without_a_jump(rng):
    period = 13.5 / 7
    rec = periodic_angle(rng, period, noise_deg=0.0)
    trimmed = TrimCycles(channel="CTr", n_cycles=7).offline(rec)
    assert trimmed.metadata["cycles"] == 7
    assert trimmed.duration_s == pytest.approx(7 * period, abs=1.5 / FS_ANGLE)
    looped = np.concatenate([trimmed.data[0], trimmed.data[0]])
    steps = np.abs(np.diff(looped))
    seam = steps[trimmed.n_samples - 1]
    assert seam <= 1.05 * steps.max()  # the seam is no larger than an ordinary step
    window = cycle_window(rec, "CTr", n_cycles=7)
    assert window.stop_s - window.start_s == pytest.approx(sum(window.periods_s))


def test_cycle_errors():
    flat = Recording(np.ones(100), 10.0, ("x",))
    with pytest.raises(ParameterError, match="flat"):
        TrimCycles(channel="x").offline(flat)
    ramp = Recording(np.linspace(0, 1, 100), 10.0, ("x",))
    with pytest.raises(ParameterError, match="no whole cycle"):
        TrimCycles(channel="x").offline(ramp)


def biphasic_spikes(rng, times_s, fs=10_000.0, seconds=1.0, amplitude=1.0, noise=0.02):
    n = round(seconds * fs)
    x = noise * rng.standard_normal(n)
    width = round(0.0006 * fs)  # 0.6 ms per phase
    shape = np.r_[np.sin(np.linspace(0, np.pi, width)), -0.6 * np.sin(np.linspace(0, np.pi, width))]
    for t in times_s:
        k = round(t * fs)
        x[k : k + shape.size] += amplitude * shape
    return Recording(x, fs, ("EMG",), ("mV",)), shape


def test_spike_detection_recovers_known_spikes(rng):
    times = np.array([0.05, 0.1234, 0.31, 0.5, 0.77, 0.9001])
    rec, shape = biphasic_spikes(rng, times)
    spikes = detect_spikes(rec, threshold=0.5, release=0.3, min_gap_s=5e-4)
    assert len(spikes) == times.size  # one spike per biphasic potential
    peak_offset = np.argmax(shape) / rec.fs
    np.testing.assert_allclose(spikes.times_s, times + peak_offset, atol=2 / rec.fs)
    np.testing.assert_allclose(spikes.peaks, 1.0, atol=0.08)
    area_expected = np.abs(shape).sum() / rec.fs
    np.testing.assert_allclose(spikes.areas, area_expected, rtol=0.2)


def test_crosstalk_below_threshold_is_gated_out(rng):
    rec, _ = biphasic_spikes(rng, [0.2, 0.6])
    crosstalk, _ = biphasic_spikes(rng, np.arange(0.3, 0.5, 0.01), amplitude=0.2, noise=0.0)
    mixed = rec.with_data(rec.data + crosstalk.data)
    gated = SpikeGate(threshold=0.5, release=0.3).offline(mixed)
    kept = np.flatnonzero(gated.data[0])
    assert kept.size > 0
    assert np.all((np.abs(kept / rec.fs - 0.2) < 0.003) | (np.abs(kept / rec.fs - 0.6) < 0.003))
    assert len(detect_spikes(mixed, threshold=0.5, release=0.3)) == 2


def test_streaming_detector_reports_the_same_spikes(rng):
    rec, _ = biphasic_spikes(rng, np.linspace(0.02, 0.95, 40))
    batch = detect_spikes(rec, threshold=0.5)
    detector = SpikeDetector(rec.fs, 1, threshold=0.5)
    start = 0
    while start < rec.n_samples:
        size = int(rng.integers(1, 300))
        detector.process(rec.data[:, start : start + size])
        start += size
    streamed = detector.spikes()
    assert len(streamed) == len(batch) == 40
    np.testing.assert_array_equal(streamed.onset, batch.onset)
    np.testing.assert_allclose(streamed.areas, batch.areas, rtol=1e-12)


def test_spike_parameters_checked():
    with pytest.raises(ParameterError):
        SpikeDetector(1000.0, 1, threshold=0.0)
    with pytest.raises(ParameterError):
        SpikeDetector(1000.0, 1, threshold=1.0, polarity="up")
