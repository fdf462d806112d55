"""Round trips through every writable format, and bad files refused with named errors."""

from pathlib import Path

import numpy as np
import pytest

from myodrive import io
from myodrive.errors import (
    EmptyFileError,
    FileFormatError,
    NonFiniteDataError,
    SamplingRateError,
    TruncatedFileError,
    UnknownFormatError,
)
from myodrive.io.c3d_format import FLOAT32_RELATIVE_RESOLUTION
from myodrive.io.edf_format import resolution
from myodrive.recording import Recording


@pytest.fixture
def emg(rng) -> Recording:
    data = 0.3 * rng.standard_normal((3, 2345))
    return Recording(
        data,
        1000.0,
        ("RF", "BF", "VM"),
        ("mV", "mV", "mV"),
        t0=0.25,
        name="trial 3",
        metadata={"subject": "S01", "side": "right"},
    )


def test_csv_round_trip_is_exact(tmp_path, emg):
    path = io.write(emg, tmp_path / "x.csv")
    back = io.read_one(path)
    np.testing.assert_array_equal(back.data, emg.data)
    assert (back.fs, back.t0, back.labels, back.units, back.name) == (
        emg.fs,
        emg.t0,
        emg.labels,
        emg.units,
        emg.name,
    )
    assert back.metadata == emg.metadata


def test_hdf5_round_trip_is_exact_for_several_recordings(tmp_path, emg):
    angle = Recording(np.linspace(0, 90, 117), 50.0, ("FX",), ("deg",), name="goniometer")
    path = io.write([emg, angle], tmp_path / "x.h5")
    back = io.read(path)
    assert [r.name for r in back] == ["trial 3", "goniometer"]
    np.testing.assert_array_equal(back[0].data, emg.data)
    np.testing.assert_array_equal(back[1].data, angle.data)
    assert back[0].metadata == emg.metadata and back[1].fs == 50.0


def test_hdf5_keeps_reported_missing_samples(tmp_path):
    data = np.ones((1, 10))
    data[0, 7:] = np.nan
    rec = Recording(data, 10.0, ("force",), missing_allowed=True)
    back = io.read_one(io.write(rec, tmp_path / "m.hdf5"))
    assert back.nan_counts == (3,)


def test_c3d_round_trip_within_float32(tmp_path, emg):
    back = io.read_one(io.write(emg, tmp_path / "x.c3d"))
    assert back.labels == emg.labels and back.units == emg.units and back.fs == emg.fs
    assert back.t0 == emg.t0 and back.name == emg.name and back.metadata == emg.metadata
    tolerance = FLOAT32_RELATIVE_RESOLUTION * np.abs(emg.data)
    assert np.all(np.abs(back.data - emg.data) <= tolerance)
    assert np.abs(back.data - emg.data).max() > 0  # float32 storage really happened


@pytest.mark.parametrize("kind", ["edf", "bdf"])
def test_edf_round_trip_within_resolution(tmp_path, emg, kind):
    back = io.read_one(io.write(emg, tmp_path / f"x.{kind}"))
    assert back.n_samples == emg.n_samples and back.labels == emg.labels
    assert back.units == emg.units and back.fs == emg.fs and back.t0 == emg.t0
    assert back.name == "x"  # EDF has no room for the name: the file stem
    for row, original in zip(back.data, emg.data, strict=True):
        step = resolution(original, kind)
        assert np.abs(row - original).max() <= step  # within one quantisation step
    bits = 16 if kind == "edf" else 24
    assert resolution(emg.data[0], kind) < 2.5 * np.ptp(emg.data[0]) / 2**bits


def test_edf_refuses_what_it_cannot_store(tmp_path):
    with pytest.raises(FileFormatError, match="16-character"):
        io.write(Recording(np.zeros((1, 10)), 10.0, ("a" * 20,)), tmp_path / "x.edf")
    with pytest.raises(FileFormatError, match="whole number"):
        io.write(Recording(np.zeros((1, 10)), 1000 / 3**0.5, ("a",)), tmp_path / "x.edf")


def test_unknown_extension_and_read_only_formats(tmp_path, emg):
    with pytest.raises(UnknownFormatError):
        io.write(emg, tmp_path / "x.wav")
    (tmp_path / "x.wav").write_bytes(b"RIFF0000")
    with pytest.raises(UnknownFormatError):
        io.read(tmp_path / "x.wav")
    with pytest.raises(UnknownFormatError, match="read only"):
        io.write(emg, tmp_path / "x.txt")


def test_missing_and_empty_files(tmp_path):
    with pytest.raises(FileNotFoundError):
        io.read(tmp_path / "absent.csv")
    for name in ("e.csv", "e.h5", "e.c3d", "e.edf", "e.txt"):
        (tmp_path / name).write_bytes(b"")
        with pytest.raises(EmptyFileError):
            io.read(tmp_path / name)


def write_text(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_csv_needs_a_rate(tmp_path):
    path = write_text(tmp_path / "n.csv", "RF [mV],BF [mV]\n1,2\n3,4\n")
    with pytest.raises(SamplingRateError, match="fs"):
        io.read(path)
    rec = io.read_one(path, fs=500.0)
    assert rec.fs == 500.0 and rec.units == ("mV", "mV")
    timed = write_text(tmp_path / "t.csv", "time_s,RF [mV]\n0.0,1\n0.002,2\n0.004,3\n")
    assert io.read_one(timed).fs == pytest.approx(500.0)
    with pytest.raises(SamplingRateError):
        io.read(timed, fs=1000.0)
    uneven = write_text(tmp_path / "u.csv", "time_s,RF\n0,1\n0.002,2\n0.005,3\n")
    with pytest.raises(SamplingRateError, match="uniform"):
        io.read(uneven)


def test_csv_bad_content(tmp_path):
    with pytest.raises(FileFormatError, match="missing header"):
        io.read(write_text(tmp_path / "h.csv", "1,2\n3,4\n"), fs=10.0)
    with pytest.raises(FileFormatError, match=r"line 3, column 2: 'abc'"):
        io.read(write_text(tmp_path / "c.csv", "a,b\n1,2\n3,abc\n"), fs=10.0)
    with pytest.raises(TruncatedFileError):
        io.read(write_text(tmp_path / "t.csv", "a,b\n1,2\n3,4\n5"), fs=10.0)
    with pytest.raises(FileFormatError, match="no data rows"):
        io.read(write_text(tmp_path / "d.csv", "a,b\n"), fs=10.0)
    with pytest.raises(NonFiniteDataError, match="line 3"):
        io.read(write_text(tmp_path / "nan.csv", "a,b\n1,2\nnan,4\n"), fs=10.0)
    with pytest.raises(NonFiniteDataError):
        io.read(write_text(tmp_path / "inf.csv", "a,b\n1,2\ninf,4\n"), fs=10.0, allow_missing=True)
    rec = io.read_one(
        write_text(tmp_path / "ok.csv", "a,b\n1,2\nnan,4\n"), fs=10.0, allow_missing=True
    )
    assert rec.nan_counts == (1, 0)


def test_truncated_binary_files(tmp_path, emg):
    for name in ("x.h5", "x.c3d", "x.edf"):
        path = io.write(emg, tmp_path / name)
        blob = path.read_bytes()
        path.write_bytes(blob[: len(blob) // 3])
        with pytest.raises(FileFormatError):
            io.read(path)


def test_foreign_hdf5_refused(tmp_path):
    import h5py

    with h5py.File(tmp_path / "f.h5", "w") as handle:
        handle["x"] = np.zeros(3)
    with pytest.raises(UnknownFormatError, match="myodrive"):
        io.read(tmp_path / "f.h5")
