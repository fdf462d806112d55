"""The HDF5 reader stays inside its file: crafted files are refused before any read."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from myodrive import io
from myodrive.errors import FileFormatError, TruncatedFileError
from myodrive.recording import Recording


def _layout(path: Path) -> h5py.File:
    handle = h5py.File(path, "w")
    handle.attrs["format"] = "myodrive"
    handle.attrs["format_version"] = 1
    return handle


def _attrs(group: h5py.Group) -> None:
    group.attrs["name"] = "crafted"
    group.attrs["fs_hz"] = 1000.0
    group.attrs["t0_s"] = 0.0
    group.attrs["labels"] = json.dumps(["a"])
    group.attrs["units"] = json.dumps(["mV"])
    group.attrs["metadata_json"] = "{}"
    group.attrs["missing_allowed"] = False


def test_external_storage_is_refused(tmp_path):
    secret = tmp_path / "secret.bin"
    secret.write_bytes(np.arange(64, dtype=np.float64).tobytes())
    path = tmp_path / "external.h5"
    with _layout(path) as handle:
        sub = handle.create_group("recordings/000")
        sub.create_dataset("data", shape=(1, 64), dtype="f8", external=[(str(secret), 0, 512)])
        _attrs(sub)
    with pytest.raises(FileFormatError, match="external files"):
        io.read(path)


def test_external_storage_of_a_system_file_is_not_converted(tmp_path):
    path = tmp_path / "passwd.h5"
    with _layout(path) as handle:
        sub = handle.create_group("recordings/000")
        sub.create_dataset("data", shape=(1, 16), dtype="u1", external=[("/etc/passwd", 0, 16)])
        _attrs(sub)
    with pytest.raises(FileFormatError, match="refused"):
        io.read(path)


def test_external_link_is_refused(tmp_path):
    other = tmp_path / "other.h5"
    io.write(Recording(np.zeros((1, 10)), 100.0, ("a",)), other)
    path = tmp_path / "link.h5"
    with _layout(path) as handle:
        handle["recordings"] = h5py.ExternalLink(str(other), "/recordings")
    with pytest.raises(FileFormatError, match="external link"):
        io.read(path)
    with _layout(path) as handle:
        group = handle.create_group("recordings")
        group["000"] = h5py.ExternalLink(str(other), "/recordings/000")
    with pytest.raises(FileFormatError, match="external link"):
        io.read(path)


def test_virtual_dataset_on_another_file_is_refused(tmp_path):
    other = tmp_path / "source.h5"
    with h5py.File(other, "w") as handle:
        handle.create_dataset("x", data=np.ones((1, 50)))
    path = tmp_path / "virtual.h5"
    layout = h5py.VirtualLayout(shape=(1, 50), dtype="f8")
    layout[:] = h5py.VirtualSource(str(other), "x", shape=(1, 50))
    with _layout(path) as handle:
        sub = handle.create_group("recordings/000")
        sub.create_virtual_dataset("data", layout)
        _attrs(sub)
    with pytest.raises(FileFormatError, match="virtual dataset"):
        io.read(path)


def test_absurd_declared_size_is_refused_before_allocation(tmp_path):
    path = tmp_path / "huge.h5"
    with _layout(path) as handle:
        sub = handle.create_group("recordings/000")
        sub.create_dataset(
            "data", shape=(1, 20 * 1024**3), dtype="f8", chunks=(1, 1 << 20), compression="gzip"
        )
        _attrs(sub)
    assert path.stat().st_size < 100_000
    with pytest.raises(FileFormatError, match="declares"):
        io.read(path)


def test_cut_off_file_is_truncated(tmp_path):
    path = io.write(
        Recording(np.random.default_rng(1).normal(size=(2, 5000)), 1e3, ("a", "b")),
        tmp_path / "x.h5",
    )
    blob = path.read_bytes()
    path.write_bytes(blob[: len(blob) // 2])
    with pytest.raises(TruncatedFileError):
        io.read(path)
