"""The built-in cockroach data and the paper's preprocessing (§II.A)."""

import math

import numpy as np
import pytest

from myodrive.datasets.cockroach import cockroach_ctr
from myodrive.errors import LengthMismatchError
from myodrive.insect.data import InsectData, default_data, prepare


@pytest.fixture(scope="module")
def raw():
    return cockroach_ctr()


def test_generator_is_reproducible_bit_for_bit(raw):
    again = cockroach_ctr()
    for first, second in zip(raw, again, strict=True):
        assert first.data.tobytes() == second.data.tobytes()


def test_rates_range_and_steps(raw):
    emg, angle = raw
    assert (emg.fs, angle.fs) == (10_000.0, 250.0)
    assert emg.labels == ("levator", "depressor") and angle.units == ("deg",)
    low, high = np.percentile(angle.data[0], [1, 99])
    assert 25 <= low <= 31 and 101 <= high <= 107  # about 28-104 deg
    starts = np.array(emg.metadata["step_starts_s"])
    assert np.mean(np.diff(starts)) == pytest.approx(3.0 / 7.0, rel=0.05)  # 7 steps in ~3 s
    spikes = emg.metadata["spike_times_s"]
    assert len(spikes["depressor"]) > 300 and len(spikes["pre_burst"]) > 10


def test_depressor_fires_in_stance_levator_in_swing(raw):
    emg, angle = raw
    t = angle.times()
    velocity = np.gradient(angle.data[0], t)
    ds = np.array(emg.metadata["spike_times_s"]["depressor"])
    lev = np.array(emg.metadata["spike_times_s"]["levator"])
    # the joint extends (angle rises) while the depressor fires, flexes while the levator does
    assert np.mean(np.interp(ds + 0.03, t, velocity) > 0) > 0.6
    assert np.mean(np.interp(lev + 0.03, t, velocity) < 0) > 0.6


def test_paper_preprocessing():
    data = default_data()
    assert data.emg.fs == pytest.approx(10_000 / math.sqrt(20) / 4)  # 559.02 Hz
    assert data.angle.fs == pytest.approx(250 / math.sqrt(20))  # 55.90 Hz
    assert data.emg.n_samples == 10 * data.angle.n_samples
    assert data.angle.metadata["steps"] == 7
    assert data.angle.duration_s == pytest.approx(13.5, abs=0.3)
    full, quarter = data.reference("full"), data.reference("quarter")
    assert quarter.mean() == pytest.approx(full.mean())
    assert np.ptp(quarter) == pytest.approx(np.ptp(full) / 4)
    # whole steps: the seam of the looped recording is about one ordinary step (the rest
    # is step-to-step variability of the animal), not a jump across the range
    assert abs(full[-1] - full[0]) <= 1.5 * np.abs(np.diff(full)).max() < 0.1 * np.ptp(full)


def test_prepare_refuses_wrong_channels(raw):
    emg, angle = raw
    with pytest.raises(LengthMismatchError):
        prepare(emg.select(["levator"]), angle)
    with pytest.raises(LengthMismatchError):
        InsectData.from_arrays(np.zeros((2, 95)), np.zeros(10), 559.0)
