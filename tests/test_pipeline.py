from pathlib import Path

import numpy as np
import pytest

from myodrive.errors import ParameterError
from myodrive.preprocess import (
    Envelope,
    MovingWindow,
    Normalise,
    OffsetRemoval,
    Pipeline,
    Rectify,
    reference_values,
)
from myodrive.recording import Recording

TOML = """
[[steps]]
kind = "offset"

[[steps]]
kind = "bandpass"
low_hz = 20.0
high_hz = 450.0

[[steps]]
kind = "notch"
base_hz = 60.0
n_harmonics = 3

[[steps]]
kind = "envelope"
cutoff_hz = 2.0

[[steps]]
kind = "resample"
fs_hz = 100.0
"""


def test_pipeline_from_toml_round_trips_and_applies(noise_recording):
    pipeline = Pipeline.from_toml(TOML)
    assert [s.kind for s in pipeline.steps] == [
        "offset",
        "bandpass",
        "notch",
        "envelope",
        "resample",
    ]
    assert Pipeline.from_toml(pipeline.to_toml()) == pipeline
    out = pipeline.apply(noise_recording)
    assert out.fs == 100.0 and out.n_samples == 400
    causal = pipeline.apply(noise_recording, "causal")
    assert causal.fs == 100.0 and causal.n_samples == 400
    assert not np.allclose(out.data, causal.data)  # zero-phase vs causal really differ


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[[steps]]\nkind = "wavelet"\n', "kind"),
        ('[[steps]]\nkind = "lowpass"\n', "cutoff_hz"),
        ('[[steps]]\nkind = "lowpass"\ncutoff_hz = -5\n', "greater than 0"),
        ('[[steps]]\nkind = "lowpass"\ncutoff_hz = 5\ncolour = "red"\n', "colour"),
        ("[[steps]\n", "not valid TOML"),
    ],
)
def test_bad_pipelines_are_refused_with_the_field_named(text, message):
    with pytest.raises(ParameterError, match=message):
        Pipeline.from_toml(text)


def test_unknown_mode(noise_recording):
    with pytest.raises(ParameterError):
        Pipeline(steps=[Rectify()]).apply(noise_recording, "sideways")


def test_moving_rms_and_mav_of_a_sine():
    fs, freq, amplitude = 1010.0, 10.0, 3.0
    t = np.arange(5050) / fs
    rec = Recording(amplitude * np.sin(2 * np.pi * freq * t), fs, ("x",))
    # a 101-sample window holds exactly one period of the sine
    rms = MovingWindow(window_s=0.1, statistic="rms").offline(rec).data[0, 500:-500]
    mav = MovingWindow(window_s=0.1, statistic="mav").offline(rec).data[0, 500:-500]
    np.testing.assert_allclose(rms, amplitude / np.sqrt(2), rtol=1e-12)
    sampled_mav = np.abs(np.sin(2 * np.pi * freq * t[:101])).mean() * amplitude
    np.testing.assert_allclose(mav, sampled_mav, rtol=1e-9)
    assert sampled_mav == pytest.approx(2 * amplitude / np.pi, rel=1e-3)
    causal = MovingWindow(window_s=0.1, statistic="rms").causal(rec).data[0]
    np.testing.assert_allclose(causal[101:], amplitude / np.sqrt(2), rtol=1e-12)


def test_normalisation_to_a_reference_contraction(noise_recording):
    envelope = Pipeline(steps=[OffsetRemoval(), Envelope()]).apply(noise_recording)
    reference = reference_values(envelope, "max")
    normalised = Normalise(reference=reference).offline(envelope)
    np.testing.assert_allclose(normalised.data.max(axis=1), 1.0)
    assert normalised.units == ("1", "1", "1")
    with pytest.raises(ParameterError):
        Normalise(reference=[1.0, -1.0, 1.0]).offline(envelope)
    with pytest.raises(ParameterError):
        reference_values(envelope.with_data(-np.abs(envelope.data)))


EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "pipelines"


def test_insect_example_pipelines_give_the_papers_rates(rng):
    emg = Recording(rng.standard_normal((2, 30_000)), 10_000.0, ("levator", "depressor"))
    angle = Recording(60 + 10 * rng.standard_normal(750), 250.0, ("CTr",), ("deg",))
    slow_emg = Pipeline.from_toml(EXAMPLES / "insect_emg.toml").apply(emg)
    slow_angle = Pipeline.from_toml(EXAMPLES / "insect_angle.toml").apply(angle)
    assert slow_emg.fs == pytest.approx(10_000 / np.sqrt(20) / 4, rel=1e-12)  # 559.02 Hz
    assert slow_angle.fs == pytest.approx(250 / np.sqrt(20), rel=1e-12)  # 55.90 Hz
    assert slow_emg.duration_s == pytest.approx(3.0 * np.sqrt(20), rel=1e-3)  # 13.4 s


def test_envelope_example_pipeline(noise_recording):
    out = Pipeline.from_toml(EXAMPLES / "emg_envelope.toml").apply(noise_recording)
    assert out.fs == noise_recording.fs and out.n_samples == noise_recording.n_samples
