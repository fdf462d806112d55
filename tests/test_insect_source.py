"""The animal's EMG and angle from a user's files: channels by label, units converted, and
the same fit whatever the column order."""

import json

import numpy as np
import pytest

from myodrive import io
from myodrive.cli.main import run
from myodrive.datasets.cockroach import cockroach_ctr
from myodrive.errors import FileFormatError, ParameterError
from myodrive.insect.data import prepare
from myodrive.insect.source import load_animal
from myodrive.io.labels import AmbiguousLabelError, MissingChannelError
from myodrive.recording import Recording


@pytest.fixture(scope="module")
def roach():
    return cockroach_ctr()


def _write(path, data, fs, labels, units):
    return io.write(Recording(np.atleast_2d(data), fs, labels, units), path)


def test_two_csv_files_swapped_columns_and_other_units(tmp_path, roach):
    emg, angle = roach
    lev, dep = emg.data
    _write(tmp_path / "emg.csv", [dep * 1000, lev * 1000], emg.fs, ("Depressor", "Lev."),
           ("uV", "uV"))  # fmt: skip
    _write(tmp_path / "angle.csv", np.radians(angle.data[0]), angle.fs, ("joint angle",), ("rad",))
    got_emg, got_angle = load_animal(tmp_path / "emg.csv", tmp_path / "angle.csv")
    assert got_emg.labels == ("levator", "depressor") and got_emg.units == ("mV", "mV")
    np.testing.assert_allclose(got_emg.data, emg.data, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(got_angle.data, angle.data, rtol=1e-12)
    assert got_emg.metadata["channels"] == {"levator": "Lev.", "depressor": "Depressor"}
    a, b = prepare(got_emg, got_angle), prepare(emg, angle)
    np.testing.assert_allclose(a.emg.data, b.emg.data, atol=1e-12)


def test_units_in_the_label_and_an_angle_at_another_rate(tmp_path, roach):
    emg, angle = roach
    _write(tmp_path / "emg.csv", emg.data, emg.fs, ("levator_mV", "depressor_mV"), ("", ""))
    slow = angle.data[0, ::2]  # 125 Hz video
    _write(tmp_path / "angle.csv", slow, angle.fs / 2, ("CTr",), ("deg",))
    got_emg, got_angle = load_animal(tmp_path / "emg.csv", tmp_path / "angle.csv")
    np.testing.assert_array_equal(got_emg.data, emg.data)
    assert got_angle.fs == 250.0 and got_angle.metadata["recorded_rate_hz"] == 125.0
    assert abs(got_angle.n_samples - angle.n_samples) <= 2


def test_refusals_name_the_fix(tmp_path, roach):
    emg, angle = roach
    _write(tmp_path / "angle.csv", angle.data, angle.fs, ("CTr",), ("deg",))
    _write(tmp_path / "a.csv", emg.data, emg.fs, ("levator", "depressor"), ("", ""))
    with pytest.raises(FileFormatError, match=r"'levator \[mV\]'"):
        load_animal(tmp_path / "a.csv", tmp_path / "angle.csv")
    _write(tmp_path / "b.csv", emg.data, emg.fs, ("ch1", "ch2"), ("mV", "mV"))
    with pytest.raises(MissingChannelError, match="--levator LABEL"):
        load_animal(tmp_path / "b.csv", tmp_path / "angle.csv")
    got, _ = load_animal(tmp_path / "b.csv", tmp_path / "angle.csv", levator="ch2",
                         depressor="ch1")  # fmt: skip
    np.testing.assert_array_equal(got.data, emg.data[::-1])
    three = np.vstack([emg.data, emg.data[:1]])
    _write(tmp_path / "c.csv", three, emg.fs, ("lev 1", "dep", "levator 2"), ("mV",) * 3)
    with pytest.raises(AmbiguousLabelError, match="name one with --levator"):
        load_animal(tmp_path / "c.csv", tmp_path / "angle.csv")
    _write(tmp_path / "d.csv", emg.data[:, ::8], emg.fs / 8, ("lev", "dep"), ("mV", "mV"))
    with pytest.raises(ParameterError, match="at least 2500 Hz"):
        load_animal(tmp_path / "d.csv", tmp_path / "angle.csv")
    _write(tmp_path / "e.csv", emg.data, emg.fs, ("lev", "dep"), ("deg", "mV"))
    with pytest.raises(FileFormatError, match="has unit 'deg'"):
        load_animal(tmp_path / "e.csv", tmp_path / "angle.csv")
    with pytest.raises(MissingChannelError, match="CTr"):
        load_animal(tmp_path / "b.csv", levator="ch1", depressor="ch2")  # no angle anywhere


def _fit(capsys, out, *options):
    with pytest.raises(SystemExit) as done:
        run(["fit", "--out", str(out), "--optimizer", "random", "--budget", "2", "--json",
             *options])  # fmt: skip
    assert done.value.code == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_fit_from_files_with_swapped_columns_equals_the_builtin(tmp_path, roach, capsys):
    emg, angle = roach
    _write(tmp_path / "emg.csv", emg.data[::-1], emg.fs, ("depressor", "levator"), ("mV",) * 2)
    _write(tmp_path / "angle.csv", angle.data, angle.fs, ("CTr",), ("deg",))
    builtin = _fit(capsys, tmp_path / "builtin")
    swapped = _fit(
        capsys, tmp_path / "files", "--data", str(tmp_path / "emg.csv"),
        "--angle", str(tmp_path / "angle.csv"),
    )  # fmt: skip
    for key in ("error_best", "params_best", "evaluations"):
        assert swapped[key] == builtin[key], key
    with pytest.raises(SystemExit) as done:
        run(["fit", "--out", str(tmp_path / "x"), "--levator", "ch1"])
    assert done.value.code == 2
    assert "need --data FILE" in capsys.readouterr().err
