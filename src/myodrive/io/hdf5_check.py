"""Checks that keep the HDF5 reader inside the file it was given.

- :func:`check_superblock` reads the signature and the superblock with :mod:`struct`
  before the HDF5 library sees the file: the end-of-file address it declares must lie
  within the file, so a cut-off file is a :class:`TruncatedFileError`.
- :func:`hard_link` follows only hard links: an external link would open another file,
  a soft link another place than the layout names.
- :func:`check_dataset` refuses external storage (raw bytes read from another file),
  virtual datasets drawing on other files, non-numeric data, and declared sizes that the
  file cannot hold (deflate compresses at most about 1032:1), before anything is read.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import TypeVar

import h5py
import numpy as np

from myodrive.errors import EmptyFileError, FileFormatError, TruncatedFileError

SIGNATURE = b"\x89HDF\r\n\x1a\n"
DEFLATE_MAX_RATIO = 1100
"""Upper bound of uncompressed / compressed bytes for deflate (at most about 1032:1)."""
COMPRESSED_CAP_BYTES = 2 * 1024**3
"""Largest compressed dataset [bytes] read from a file smaller than a quarter of it."""

_Node = TypeVar("_Node", h5py.Group, h5py.Dataset)


def _signature_offset(blob: bytes) -> int | None:
    """Offset of the HDF5 signature: 0, 512, 1024, 2048, ... (after a user block)."""
    offset = 0
    while offset + len(SIGNATURE) <= len(blob):
        if blob[offset : offset + len(SIGNATURE)] == SIGNATURE:
            return offset
        offset = 512 if offset == 0 else 2 * offset
    return None


def check_superblock(file: Path) -> None:
    """Refuse a file without the HDF5 signature or shorter than its superblock declares.

    Raises
    ------
    FileFormatError
        No signature, an unknown superblock version or address size.
    TruncatedFileError
        The superblock, or the end-of-file address it declares, lies past the file's end.
    """
    size = file.stat().st_size
    with file.open("rb") as handle:
        head = handle.read(min(size, 1 << 20))
    start = _signature_offset(head)
    if start is None:
        raise FileFormatError(file, "not an HDF5 file (no HDF5 signature)")
    sb = head[start:]
    if len(sb) < 16:
        raise TruncatedFileError(file, "the file ends inside the HDF5 superblock")
    version = sb[8]
    if version in (0, 1):
        offsets, lengths = sb[13], sb[14]
        base_at = 24 if version == 0 else 28
    elif version in (2, 3):
        offsets, lengths = sb[9], sb[10]
        base_at = 12
    else:
        raise FileFormatError(file, f"unknown HDF5 superblock version {version}")
    if offsets not in (2, 4, 8) or lengths not in (2, 4, 8):
        raise FileFormatError(
            file, f"HDF5 superblock declares {offsets}-byte addresses, {lengths}-byte lengths"
        )
    eof_at = base_at + 2 * offsets
    if len(sb) < eof_at + offsets:
        raise TruncatedFileError(file, "the file ends inside the HDF5 superblock")
    code = {2: "<H", 4: "<I", 8: "<Q"}[offsets]
    (base,) = struct.unpack_from(code, sb, base_at)
    (eof,) = struct.unpack_from(code, sb, eof_at)
    if eof >= (1 << (8 * offsets)) - 1 or base > size:
        raise FileFormatError(file, "the HDF5 superblock holds undefined addresses")
    if base + eof > size:
        raise TruncatedFileError(
            file, f"{size} bytes, the HDF5 superblock declares {base + eof} (the file is cut off)"
        )


def check_global_heaps(file: Path) -> None:
    """Refuse a global heap collection (where variable-length strings live) whose objects
    do not tile it: the HDF5 library can loop for ever on such a collection.

    A collection is ``GCOL``, version 1, three zero bytes, its size (8 bytes, >= 4096),
    then objects: index (2), reference count (2), reserved (4), size (8), data padded to
    8 bytes; index 0 is the free space that ends it.
    """
    blob = file.read_bytes()
    at = blob.find(b"GCOL")
    while at >= 0:
        if blob[at + 4 : at + 8] == b"\x01\x00\x00\x00" and at + 16 <= len(blob):
            (size,) = struct.unpack_from("<Q", blob, at + 8)
            if size >= 4096 and at + size <= len(blob):
                _check_collection(file, blob, at, size)
        at = blob.find(b"GCOL", at + 4)


def _check_collection(file: Path, blob: bytes, start: int, size: int) -> None:
    pos, end = start + 16, start + size
    while pos + 16 <= end:
        index, _, _, length = struct.unpack_from("<HHIQ", blob, pos)
        if index == 0:
            return
        step = 16 + (length + 7) // 8 * 8
        if length == 0 or pos + step > end:
            break
        pos += step
    if pos != end:
        raise FileFormatError(file, f"damaged HDF5 global heap at byte {start}")


def hard_link(file: Path, parent: h5py.Group, name: str, kind: type[_Node]) -> _Node:
    """``parent[name]`` reached through a hard link, and of type ``kind``.

    Raises
    ------
    KeyError
        No such member.
    FileFormatError
        A soft or external link, or a member of another kind.
    """
    link = parent.get(name, getlink=True)
    if link is None:
        raise KeyError(name)
    if isinstance(link, h5py.ExternalLink):
        raise FileFormatError(
            file, f"{parent.name}/{name} is an external link to {link.filename!r}: refused"
        )
    if not isinstance(link, h5py.HardLink):
        raise FileFormatError(file, f"{parent.name}/{name} is a soft link: refused")
    node = parent[name]
    if not isinstance(node, kind):
        raise FileFormatError(file, f"{node.name} is not an HDF5 {kind.__name__.lower()}")
    return node


def check_dataset(file: Path, dataset: h5py.Dataset, what: str) -> None:
    """Refuse a dataset that reads outside the file or declares more than it can hold."""
    if dataset.external:
        names = sorted({str(entry[0]) for entry in dataset.external})
        raise FileFormatError(file, f"{what}: data stored in external files {names}: refused")
    if dataset.is_virtual:
        outside = sorted(
            {src.file_name for src in dataset.virtual_sources() if src.file_name != "."}
        )
        if outside:
            raise FileFormatError(
                file, f"{what}: a virtual dataset drawing on other files {outside}: refused"
            )
    if dataset.dtype.kind not in "biuf" or dataset.ndim not in (1, 2):
        raise FileFormatError(
            file,
            f"{what}: data of type {dataset.dtype} and shape {dataset.shape}, "
            "expected a 2-D numeric array",
        )
    if 0 in dataset.shape:
        raise EmptyFileError(file, f"{what}: data of shape {dataset.shape} holds no sample")
    size = file.stat().st_size
    declared = int(np.prod(dataset.shape, dtype=np.float64)) * dataset.dtype.itemsize
    if dataset.chunks is None or dataset.compression is None:
        limit = size
    else:
        limit = min(DEFLATE_MAX_RATIO * size, max(COMPRESSED_CAP_BYTES, 4 * size))
    if declared > limit:
        raise FileFormatError(
            file,
            f"{what}: shape {dataset.shape} declares {declared} bytes, more than a "
            f"{size}-byte file can hold",
        )
