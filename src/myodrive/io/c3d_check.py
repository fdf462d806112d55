"""A C3D file's header and parameter section read with :mod:`struct` and checked against
the file's size before ezc3d sees it (ezc3d trusts its input: a damaged file can crash
the process or loop for ever).

Header block (512 bytes, 16-bit words, 1-based): byte 1 parameter block, byte 2 the key
0x50, word 2 points, word 3 analog values per frame, words 4-5 first and last frame,
words 7-8 scale (float, < 0: float data), word 9 data start block, word 10 analog samples
per frame, words 11-12 frame rate. Parameter section: 4 bytes (reserved, reserved, number
of blocks, processor type 84 = Intel), then groups (negative id) and parameters (positive
id: the group's), each ``nchars, id, name, offset to the next entry (int16),`` then for a
parameter ``type (-1 char, 1 byte, 2 int16, 4 float), ndims, dims, values,`` and a
description. Only Intel (little-endian, IEEE float) files are read.
"""

from __future__ import annotations

import math
import re
import struct
from pathlib import Path

from myodrive.errors import FileFormatError, TruncatedFileError

Parameters = dict[tuple[str, str], tuple[int, tuple[int, ...], bytes]]
"""(group, name) -> (type, dimensions, raw values)."""

_SIZES = {-1: 1, 1: 1, 2: 2, 4: 4}
_CODES = {1: "B", 2: "h", 4: "f"}
MAX_FRAMES = 65534
_NAME = re.compile(r"^[A-Z0-9_]+$")


def _parameters(blob: bytes, start: int, end: int, file: Path) -> Parameters:
    groups: dict[int, str] = {}
    entries: list[tuple[int, str, int, tuple[int, ...], bytes]] = []
    pos = start + 4
    while pos + 2 <= end:
        nchars, ident = struct.unpack_from("<bb", blob, pos)
        if nchars == 0 or ident == 0:
            break
        name_end = pos + 2 + abs(nchars)
        if name_end + 2 > end:
            raise FileFormatError(file, f"C3D parameter entry at byte {pos} runs past its section")
        name = blob[pos + 2 : name_end].decode("latin-1")
        if not _NAME.match(name):
            # the standard's names are upper-case ASCII; ezc3d matches them exactly and
            # crashes on a parameter it then cannot find
            raise FileFormatError(file, f"C3D name {name!r} at byte {pos} is not A-Z, 0-9, _")
        (offset,) = struct.unpack_from("<h", blob, name_end)
        following = name_end + offset if offset else end
        if offset and not name_end + 2 < following <= end:
            raise FileFormatError(
                file, f"C3D parameter {name!r}: offset {offset} leaves its section"
            )
        cursor = name_end + 2
        if ident < 0:
            if -ident in groups:
                raise FileFormatError(file, f"C3D group id {-ident} is defined twice")
            groups[-ident] = name
        else:
            if cursor + 2 > following:
                raise FileFormatError(file, f"C3D parameter {name!r} is cut off")
            kind, ndims = struct.unpack_from("<bB", blob, cursor)
            if (
                kind not in _SIZES
                or ndims > 7
                or (kind == -1 and ndims == 0)  # text needs a length: ezc3d crashes on none
                or cursor + 2 + ndims > following
            ):
                raise FileFormatError(file, f"C3D parameter {name!r}: type {kind}, {ndims} dims")
            dims = tuple(blob[cursor + 2 : cursor + 2 + ndims])
            size = _SIZES[kind] * math.prod(dims)
            values_at = cursor + 2 + ndims
            if values_at + size + 1 > following:
                raise FileFormatError(file, f"C3D parameter {name!r}: values run past the entry")
            entries.append((ident, name, kind, dims, blob[values_at : values_at + size]))
            cursor = values_at + size
        if cursor >= following or cursor + 1 + blob[cursor] > following:
            raise FileFormatError(file, f"C3D entry {name!r}: description runs past the entry")
        if not offset:
            break
        pos = following
    params: Parameters = {}
    for ident, name, kind, dims, raw in entries:
        if ident not in groups:
            raise FileFormatError(file, f"C3D parameter {name!r} belongs to no group ({ident})")
        key = (groups[ident], name)
        if key in params:
            raise FileFormatError(file, f"C3D parameter {key[0]}:{key[1]} is defined twice")
        params[key] = (kind, dims, raw)
    return params


def _numbers(params: Parameters, key: tuple[str, str], file: Path) -> list[float]:
    if key not in params:
        raise FileFormatError(file, f"C3D parameter {key[0]}:{key[1]} is missing")
    kind, _, raw = params[key]
    if kind == -1:
        raise FileFormatError(file, f"C3D parameter {key[0]}:{key[1]} holds text, not numbers")
    code = _CODES[kind]
    values = [float(v) for v in struct.unpack(f"<{len(raw) // _SIZES[kind]}{code}", raw)]
    if not all(math.isfinite(v) for v in values):
        raise FileFormatError(file, f"C3D parameter {key[0]}:{key[1]} holds NaN or inf")
    return values


def _count(params: Parameters, key: tuple[str, str], file: Path, least: int) -> int:
    if key not in params:
        raise FileFormatError(file, f"C3D parameter {key[0]}:{key[1]} is missing")
    kind, dims, raw = params[key]
    count = (dims[-1] if len(dims) > 1 else 1) if kind == -1 else len(raw) // _SIZES[kind]
    if count < least:
        raise FileFormatError(
            file, f"C3D parameter {key[0]}:{key[1]} holds {count} values for {least} channels"
        )
    return count


def check_c3d(file: Path) -> None:
    """Refuse a C3D file whose header, parameters or data size are inconsistent.

    Raises
    ------
    TruncatedFileError
        The file ends before its header, parameter section or declared frames.
    FileFormatError
        Anything else inconsistent: the key byte, pointers, parameter entries, a missing
        or malformed POINT/ANALOG parameter, counts the header and parameters disagree on.
    """
    blob = file.read_bytes()
    if len(blob) < 512:
        raise TruncatedFileError(file, f"{len(blob)} bytes: shorter than a C3D header block")
    block, key = blob[0], blob[1]
    if key != 0x50 or block < 2:
        raise FileFormatError(file, "not a C3D file (header key or parameter block pointer)")
    start = (block - 1) * 512
    if len(blob) < start + 4:
        raise TruncatedFileError(file, "the file ends before the C3D parameter section")
    n_blocks, processor = blob[start + 2], blob[start + 3]
    if processor != 84:
        raise FileFormatError(file, f"C3D processor type {processor}: only Intel (84) is read")
    end = start + n_blocks * 512
    if n_blocks < 1 or len(blob) < end:
        raise TruncatedFileError(file, f"the C3D parameter section ({n_blocks} blocks) is cut off")
    params = _parameters(blob, start, end, file)
    points, analogs, first, last = struct.unpack_from("<HHHH", blob, 2)
    (scale,) = struct.unpack_from("<f", blob, 12)
    data_start, per_frame = struct.unpack_from("<HH", blob, 16)
    (rate,) = struct.unpack_from("<f", blob, 20)
    used = _numbers(params, ("POINT", "USED"), file)
    channels = _numbers(params, ("ANALOG", "USED"), file)
    if used[:1] != [points] or not channels or channels[0] < 0:
        raise FileFormatError(file, "C3D header and POINT:USED / ANALOG:USED disagree")
    n_analog = int(channels[0])
    if analogs != n_analog * per_frame or (n_analog and per_frame == 0):
        raise FileFormatError(
            file,
            f"C3D header: {analogs} analog values per frame for "
            f"{n_analog} channels x {per_frame} samples",
        )
    for name, least in (("LABELS", n_analog), ("SCALE", n_analog), ("OFFSET", n_analog)):
        _count(params, ("ANALOG", name), file, least)
    if points:
        _count(params, ("POINT", "LABELS"), file, points)
    for key_name in (
        ("POINT", "SCALE"),
        ("POINT", "RATE"),
        ("ANALOG", "RATE"),
        ("ANALOG", "GEN_SCALE"),
        ("ANALOG", "SCALE"),
        ("ANALOG", "OFFSET"),
    ):
        if not _numbers(params, key_name, file):
            raise FileFormatError(file, f"C3D parameter {key_name[0]}:{key_name[1]} is empty")
    point_scale = _numbers(params, ("POINT", "SCALE"), file)[0]
    if not (math.isfinite(scale) and math.isfinite(rate) and rate > 0) or (scale < 0) != (
        point_scale < 0
    ):
        raise FileFormatError(file, "C3D header scale or frame rate is invalid")
    if not 1 <= first <= last <= MAX_FRAMES:
        raise FileFormatError(file, f"C3D frames {first}..{last}: need 1 <= first <= last < 65535")
    if data_start < block + n_blocks:
        raise FileFormatError(file, f"C3D data block {data_start} lies inside the parameters")
    word = 4 if scale < 0 else 2
    expected = (data_start - 1) * 512 + (last - first + 1) * (4 * points + analogs) * word
    if len(blob) < expected:
        raise TruncatedFileError(
            file, f"{len(blob)} bytes, the header's {last - first + 1} frames need {expected}"
        )
