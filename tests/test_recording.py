import math

import numpy as np
import pytest

from myodrive.errors import (
    ChannelError,
    LengthMismatchError,
    NonFiniteDataError,
    RecordingError,
    SamplingRateError,
)
from myodrive.recording import Recording, stack


def make(n=100, fs=100.0, **kw):
    return Recording(
        np.arange(2 * n, dtype=float).reshape(2, n), fs, ("x", "y"), ("mV", "deg"), **kw
    )


def test_basic_properties_and_times():
    rec = make(t0=1.5)
    assert rec.n_channels == 2 and rec.n_samples == 100
    assert rec.duration_s == pytest.approx(1.0)
    times = rec.times()
    assert times[0] == 1.5 and times[-1] == pytest.approx(1.5 + 99 / 100)
    assert rec.channel("y")[0] == 100.0 and rec.unit("y") == "deg"


def test_data_is_copied_and_read_only():
    source = np.zeros((1, 10))
    rec = Recording(source, 10.0, ("a",))
    source[0, 0] = 5.0
    assert rec.data[0, 0] == 0.0
    with pytest.raises(ValueError, match="read-only"):
        rec.data[0, 0] = 1.0


@pytest.mark.parametrize("fs", [0.0, -1.0, math.nan, math.inf, None, "100", True])
def test_bad_sampling_rate(fs):
    with pytest.raises(SamplingRateError):
        Recording(np.zeros((1, 5)), fs, ("a",))


def test_labels_validated():
    with pytest.raises(ChannelError):
        Recording(np.zeros((2, 5)), 10.0, ("a", "a"))
    with pytest.raises(ChannelError):
        Recording(np.zeros((1, 5)), 10.0, (" ",))
    with pytest.raises(LengthMismatchError):
        Recording(np.zeros((2, 5)), 10.0, ("a",))
    with pytest.raises(LengthMismatchError):
        Recording(np.zeros((2, 5)), 10.0, ("a", "b"), ("mV",))
    with pytest.raises(RecordingError):
        Recording(np.zeros((1, 2, 3)), 10.0, ("a",))


def test_nan_only_when_reported_and_inf_never():
    data = np.zeros((1, 5))
    data[0, 2] = np.nan
    with pytest.raises(NonFiniteDataError):
        Recording(data, 10.0, ("a",))
    rec = Recording(data, 10.0, ("a",), missing_allowed=True)
    assert rec.nan_counts == (1,)
    data[0, 2] = np.inf
    with pytest.raises(NonFiniteDataError):
        Recording(data, 10.0, ("a",), missing_allowed=True)


def test_select_and_between():
    rec = make(t0=2.0)
    sub = rec.select(["y"])
    assert sub.labels == ("y",) and sub.units == ("deg",)
    with pytest.raises(ChannelError):
        rec.select(["z"])
    window = rec.between(2.1, 2.3)
    assert window.n_samples == 20 and window.t0 == pytest.approx(2.1)
    assert window.data[0, 0] == 10.0
    with pytest.raises(RecordingError):
        rec.between(10.0, 11.0)


def test_stack_refuses_mixed_rates_and_lengths():
    emg = make(fs=1000.0)
    angle = Recording(np.zeros((1, 100)), 50.0, ("FX",))
    with pytest.raises(SamplingRateError):
        stack([emg, angle])
    with pytest.raises(LengthMismatchError):
        stack([emg, Recording(np.zeros((1, 99)), 1000.0, ("z",))])
    joined = stack([emg, Recording(np.ones((1, 100)), 1000.0, ("z",))])
    assert joined.labels == ("x", "y", "z")
