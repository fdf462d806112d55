"""Any step, any parameters, any length and rate: a result or a MyodriveError, quickly."""

from __future__ import annotations

import contextlib
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from myodrive.errors import MyodriveError, SignalTooShortError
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
    Rectify,
    Resample,
    SpikeGate,
    TimeScale,
    TrimCycles,
)
from myodrive.recording import Recording

LIMIT_S = 10.0
wide = st.one_of(
    st.floats(min_value=1e-9, max_value=1e12, allow_nan=False),
    st.sampled_from([-1.0, 0.0, 1e-300, 0.5, 2.0, 20.0, 50.0, 450.0, 1e300]),
)
order = st.integers(min_value=-2, max_value=50)
STEPS = {
    Bandpass: {"low_hz": wide, "high_hz": wide, "order": order},
    Highpass: {"cutoff_hz": wide, "order": order},
    Lowpass: {"cutoff_hz": wide, "order": order},
    LowpassSpec: {"pass_hz": wide, "stop_hz": wide, "ripple_db": wide, "attenuation_db": wide},
    Notch: {"base_hz": wide, "quality": wide},
    Envelope: {"cutoff_hz": wide, "order": order},
    MovingWindow: {"window_s": wide},
    OffsetRemoval: {"baseline_s": wide},
    Resample: {"fs_hz": wide, "max_denominator": st.integers(1, 10**7)},
    TimeScale: {"slow_by": wide},
    SpikeGate: {"threshold": wide, "min_gap_s": wide},
    Normalise: {"reference": st.lists(wide, min_size=1, max_size=3)},
    TrimCycles: {"channel": st.just("c0")},
    Rectify: {},
}


@st.composite
def cases(draw):
    kind = draw(st.sampled_from(sorted(STEPS, key=lambda k: k.__name__)))
    params = {name: draw(strategy) for name, strategy in STEPS[kind].items()}
    n = draw(st.integers(min_value=1, max_value=400))
    fs = draw(st.one_of(wide, st.sampled_from([1000.0, 2000.0, 200.0])))
    channels = draw(st.integers(min_value=1, max_value=2))
    return kind, params, n, fs, channels


def _run(kind, params, n, fs, channels):
    step = kind(**params)
    data = np.random.default_rng(n).normal(size=(channels, n))
    rec = Recording(data, fs, tuple(f"c{k}" for k in range(channels)))
    step.offline(rec)
    step.causal(rec)
    stream = step.streamer(fs, channels)
    stream.process(data[:, : n // 2])
    stream.process(data[:, n // 2 :])


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cases())
@example((Notch, {"base_hz": 1.0000000000000003e-09, "quality": 1.0}, 1, 1e300, 1))  # inf count
@example((Resample, {"fs_hz": 179769314.0, "max_denominator": 1}, 1, 1e-300, 1))  # inf ratio
def test_every_step_returns_or_raises_a_myodrive_error_quickly(case):
    started = time.monotonic()
    with contextlib.suppress(MyodriveError):
        _run(*case)
    assert time.monotonic() - started < LIMIT_S, case


def test_short_recording_names_the_length_the_filter_needs():
    rec = Recording(np.ones((1, 20)), 1000.0, ("a",))
    with pytest.raises(SignalTooShortError, match="needs at least 28"):
        Envelope(cutoff_hz=2.0, order=8).offline(rec)
    one = Recording(np.ones((1, 1)), 1000.0, ("a",))
    with pytest.raises(SignalTooShortError):
        Envelope().offline(one)


def test_window_longer_than_the_recording_averages_everything():
    rec = Recording(np.arange(1.0, 6.0), 10.0, ("a",))
    out = MovingWindow(window_s=100.0, statistic="mav").offline(rec)
    np.testing.assert_allclose(out.data, 3.0)


def test_extreme_rates_and_huge_specifications_are_parameter_errors():
    rec = Recording(np.random.default_rng(0).normal(size=(1, 3000)), 1e-6, ("a",))
    with pytest.raises(MyodriveError):
        Lowpass(cutoff_hz=1e-300, order=12).offline(rec)
    fast = Recording(np.zeros((1, 100)), 1e9, ("a",))
    with pytest.raises(MyodriveError, match="order"):
        LowpassSpec(pass_hz=100.0, stop_hz=100.001).offline(fast)
    with pytest.raises(MyodriveError):
        Resample(fs_hz=1e9).offline(Recording(np.zeros((1, 10_000)), 1.0, ("a",)))
