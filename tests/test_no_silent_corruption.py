"""Damage that would otherwise load as plausible data is refused with a named error."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from myodrive import io
from myodrive.errors import (
    EmptyFileError,
    EmptyRecordingError,
    FileFormatError,
    TimeColumnError,
    TruncatedFileError,
)
from myodrive.recording import Recording


@pytest.fixture
def signal() -> Recording:
    data = np.random.default_rng(7).normal(size=(2, 7384))
    return Recording(data, 1000.0, ("RF", "BF"), ("mV", "mV"), t0=0.5, name="s")


def _csv_lines(tmp_path, signal):
    path = io.write(signal, tmp_path / "x.csv")
    return path, path.read_text().splitlines(keepends=True)


@pytest.mark.parametrize("damage", ["delete", "duplicate", "swap", "delete_first"])
def test_csv_rows_deleted_repeated_or_swapped_are_refused(tmp_path, signal, damage):
    path, lines = _csv_lines(tmp_path, signal)
    first = next(i for i, line in enumerate(lines) if line.startswith("time_s")) + 1
    k = first + 100
    if damage == "delete":
        del lines[k]
    elif damage == "duplicate":
        lines.insert(k, lines[k])
    elif damage == "swap":
        lines[k], lines[k + 1] = lines[k + 1], lines[k]
    else:
        del lines[first]
    path.write_text("".join(lines))
    with pytest.raises(TimeColumnError, match="missing, repeated or out of order"):
        io.read(path)


def test_csv_time_column_at_printed_precision_is_accepted(tmp_path):
    rows = "\n".join(f"{k / 1000:.3f},{np.sin(k / 50):.4f}" for k in range(3000))
    path = tmp_path / "rounded.csv"
    path.write_text(f"# fs_hz = 1000.0\ntime_s,x [mV]\n{rows}\n")
    rec = io.read_one(path)
    assert rec.n_samples == 3000 and rec.fs == 1000.0


def _edf(tmp_path, signal):
    path = io.write(signal, tmp_path / "x.edf")
    return path, bytearray(path.read_bytes())


def test_edf_with_lowered_record_count_is_refused(tmp_path, signal):
    path, blob = _edf(tmp_path, signal)
    assert blob[236:244].strip() == b"8"
    blob[236:244] = b"4".ljust(8)
    path.write_bytes(bytes(blob))
    with pytest.raises(FileFormatError, match="header declares 4 records"):
        io.read(path)


def test_edf_whose_sample_count_disagrees_with_its_records_is_refused(tmp_path, signal):
    path, blob = _edf(tmp_path, signal)
    at = blob.index(b"myodrive_n=7384")
    blob[at : at + 15] = b"myodrive_n=9384"
    path.write_bytes(bytes(blob))
    with pytest.raises(FileFormatError, match="myodrive_n=9384"):
        io.read(path)


def test_edf_cut_off_is_truncated(tmp_path, signal):
    path, blob = _edf(tmp_path, signal)
    path.write_bytes(bytes(blob[:-100]))
    with pytest.raises(TruncatedFileError):
        io.read(path)


@pytest.mark.parametrize("shape", [(0, 10), (2, 0), (0, 0)])
def test_recording_without_channels_or_samples_is_refused(shape):
    with pytest.raises(EmptyRecordingError, match="at least one channel and one sample"):
        Recording(np.zeros(shape), 100.0, tuple(f"c{k}" for k in range(shape[0])))


def test_csv_without_rows_or_channels_is_empty(tmp_path):
    path = tmp_path / "header.csv"
    path.write_text("# fs_hz = 100.0\ntime_s,a [mV]\n")
    with pytest.raises(EmptyFileError):
        io.read(path)
    path.write_text("# fs_hz = 100.0\ntime_s\n0\n0.01\n")
    with pytest.raises(EmptyFileError):
        io.read(path)


def test_edf_without_records_is_empty(tmp_path, signal):
    path, blob = _edf(tmp_path, signal)
    blob[236:244] = b"0".ljust(8)
    path.write_bytes(bytes(blob[:1024]))
    with pytest.raises(EmptyFileError):
        io.read(path)


def test_hdf5_without_samples_is_empty(tmp_path, signal):
    path = io.write(signal, tmp_path / "x.h5")
    with h5py.File(path, "a") as handle:
        del handle["recordings/000/data"]
        handle["recordings/000"].create_dataset("data", shape=(2, 0), dtype="f8")
    with pytest.raises(EmptyFileError):
        io.read(path)
