"""The streaming form of every step, fed chunks of random sizes, equals the causal batch."""

import numpy as np
import pytest

from myodrive.errors import LengthMismatchError, NonFiniteDataError, NotStreamableError
from myodrive.preprocess import (
    Bandpass,
    Envelope,
    Highpass,
    Lowpass,
    LowpassSpec,
    MovingWindow,
    Normalise,
    Notch,
    OffsetRemoval,
    Pipeline,
    Rectify,
    Resample,
    SpikeGate,
    TimeScale,
    TrimCycles,
)

STEPS = [
    OffsetRemoval(),
    OffsetRemoval(baseline_s=0.5),
    Bandpass(low_hz=20, high_hz=450),
    Highpass(cutoff_hz=10),
    Lowpass(cutoff_hz=40, order=4),
    LowpassSpec(pass_hz=224, stop_hz=279.5),
    Notch(base_hz=50),
    Rectify(),
    Envelope(),
    MovingWindow(window_s=0.05, statistic="rms"),
    MovingWindow(window_s=0.02, statistic="mav"),
    Normalise(reference=[2.0, 3.0, 4.0]),
    Resample(fs_hz=500),
    Resample(fs_hz=3000),
    Resample(fs_hz=559.0, max_denominator=2000),
    TimeScale(length_ratio=20),
    SpikeGate(threshold=2.5),
]


def stream_in_chunks(streamer, data, rng):
    outputs, start = [], 0
    while start < data.shape[1]:
        size = int(rng.integers(0, 700))
        outputs.append(streamer.process(data[:, start : start + size]))
        start += size
    return np.concatenate(outputs, axis=1)


@pytest.mark.parametrize("step", STEPS, ids=lambda s: f"{s.kind}")
def test_chunked_stream_equals_causal_batch(step, noise_recording, rng):
    batch = step.causal(noise_recording)
    streamer = step.streamer(noise_recording.fs, noise_recording.n_channels)
    chunked = stream_in_chunks(streamer, noise_recording.data, rng)
    assert chunked.shape == batch.data.shape
    np.testing.assert_allclose(chunked, batch.data, rtol=0, atol=1e-12)
    assert streamer.fs_out == pytest.approx(batch.fs)


def test_one_sample_at_a_time(noise_recording):
    step = Envelope()
    streamer = step.streamer(noise_recording.fs, 3)
    ticks = np.hstack([streamer.process(noise_recording.data[:, k : k + 1]) for k in range(2000)])
    np.testing.assert_allclose(
        ticks, step.causal(noise_recording.samples(0, 2000)).data, atol=1e-12
    )


def test_pipeline_streamer_equals_pipeline_causal(noise_recording, rng):
    pipeline = Pipeline(
        steps=[
            OffsetRemoval(),
            Bandpass(low_hz=20, high_hz=450),
            Notch(),
            Envelope(),
            Resample(fs_hz=100),
            TimeScale(slow_by=2.0),
        ]
    )
    batch = pipeline.apply(noise_recording, "causal")
    chunked = stream_in_chunks(pipeline.streamer(noise_recording.fs, 3), noise_recording.data, rng)
    np.testing.assert_allclose(chunked, batch.data, atol=1e-12)
    assert batch.fs == 50.0


def test_streamers_reject_bad_chunks(noise_recording):
    streamer = Envelope().streamer(2000.0, 3)
    with pytest.raises(LengthMismatchError):
        streamer.process(np.zeros((2, 10)))
    bad = np.zeros((3, 10))
    bad[1, 3] = np.nan
    with pytest.raises(NonFiniteDataError):
        streamer.process(bad)


def test_trim_cycles_has_no_streaming_form(noise_recording):
    with pytest.raises(NotStreamableError):
        TrimCycles(channel="a").streamer(2000.0, 3)
