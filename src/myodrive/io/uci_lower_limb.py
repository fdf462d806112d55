"""Loader for the UCI "EMG Dataset in Lower Limb" text files (Sanchez & Sotelo, CC BY 4.0).

Biometrics DataLOG MWX8 export: a header of ``File Name:`` and one ``Channel k: 'NAME', N
values, engineering units: U, ...`` line per channel (optionally a ``Digitals combined``
line), a blank line, then tab-separated rows: RF, BF, VM, ST [mV] and FX knee angle [deg]
in the files at hand (names, order and count vary between exports), optionally a digital
event column. EMG is sampled at 1000 Hz.

Quirks handled (see the data set's README):

- CRLF, bare CR or LF line ends; UTF-8 (with or without a byte-order mark), Windows
  cp1252 or Latin-1 text; channel numbering that does not start at 1;
- channel names as other subjects' exports write them (Spanish names in the A files,
  case, prefixes such as ``EMG``, abbreviations, typos): matched by the rule of
  :mod:`myodrive.io.labels`, never against a fixed list; the goniometer found by name or
  unit wherever its column is;
- a measured goniometer rate of zero, above the EMG rate or not dividing it: refused;
- the goniometer logged at 50 Hz and interpolated by the logger to 1000 Hz (header says
  "extrapolated from 50 to 1000 samples per second"): the angle is returned as its own
  Recording at its native 50 Hz (every 20th logged row, so its length is the declared
  count), or as logged at 1000 Hz with ``goniometer="logged"``;
- angle rows running past the EMG (empty EMG fields) and a last row holding only the
  four EMG values;
- identical recordings under two names (the ``sen`` and ``pie`` files of subjects 1N and
  2N): ``metadata["samples_sha1"]``, a digest of the data rows, is equal for such files,
  so a per-subject report can count them once;
- a stray character glued to a number (``7.5V`` in 1Nmar.txt): the cell is set to NaN
  and reported in ``metadata["corrupt_cells"]`` (never silently repaired).
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Literal

import numpy as np

from myodrive.errors import FileFormatError, ParameterError, TruncatedFileError
from myodrive.io._common import decode_text_lines, existing_file
from myodrive.io.labels import MissingChannelError, matcher
from myodrive.recording import Recording
from myodrive.units import convert, parse_unit, quantity

EMG_RATE_HZ = 1000.0
SOURCE = "UCI EMG Dataset in Lower Limb (Sanchez & Sotelo), CC BY 4.0"
ANGLE = "FX"
ENCODINGS = ("utf-8-sig", "cp1252", "latin-1")
_CHANNEL_LINE = re.compile(
    r"^Channel\s+(?P<number>\d+):\s*'(?P<name>[^']*)',\s*(?P<count>\d+)\s+values,\s*"
    r"engineering units:\s*(?P<unit>[^,]*)(?P<rest>.*)$"
)
_UPSAMPLED = re.compile(
    r"extrapolated from (?P<src>[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?) to "
    r"(?P<dst>[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)"
)
_GLUED = re.compile(r"^\s*(-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)[A-Za-z]+\s*$")
_MAX_COUNT = 10**9  # declared values per channel: more than any logger's memory


def looks_like_uci(path: Path) -> bool:
    """True when the file starts with the DataLOG export's ``File Name:`` line (after an
    optional UTF-8 byte-order mark)."""
    with path.open("rb") as handle:
        head = handle.read(13)
    return head.removeprefix(b"\xef\xbb\xbf").startswith(b"File Name:")


def _native_rate(rest: str, line: int, path: Path) -> float:
    upsampled = _UPSAMPLED.search(rest)
    if upsampled is None:
        return EMG_RATE_HZ
    native, logged = float(upsampled.group("src")), float(upsampled.group("dst"))
    where = f"line {line}: 'extrapolated from {upsampled.group('src')} to {upsampled.group('dst')}'"
    if logged != EMG_RATE_HZ:
        raise FileFormatError(path, f"{where}: logged rate must be {EMG_RATE_HZ:g}, the EMG rate")
    if not 0 < native <= logged:
        raise FileFormatError(
            path, f"{where}: the measured rate must lie in (0, {logged:g}] samples per second"
        )
    factor = logged / native
    if abs(factor - round(factor)) > 1e-9 * factor:
        raise FileFormatError(
            path, f"{where}: {logged:g} is not a whole multiple of {native:g} samples per second"
        )
    return native


def _parse_header(
    lines: list[str], path: Path, aliases: Mapping[str, Iterable[str]] | str | Path | None
) -> tuple[list[dict[str, object]], bool, int]:
    if not lines or not lines[0].startswith("File Name:"):
        raise FileFormatError(path, "missing header: the first line is not 'File Name: ...'")
    channels: list[dict[str, object]] = []
    has_digital = False
    index = 1
    while index < len(lines) and lines[index].strip():
        line = lines[index].strip()
        match = _CHANNEL_LINE.match(line)
        if match:
            count = int(match.group("count"))
            if count > _MAX_COUNT:
                raise FileFormatError(path, f"line {index + 1}: {count} values is not plausible")
            written_unit = match.group("unit").strip()
            channels.append(
                {
                    "name": match.group("name").strip(),
                    "count": count,
                    "unit": parse_unit(written_unit) or written_unit,
                    "native_hz": _native_rate(match.group("rest"), index + 1, path),
                }
            )
        elif line.startswith("Digitals combined"):
            has_digital = True
        else:
            raise FileFormatError(path, f"line {index + 1}: unexpected header line {line[:60]!r}")
        index += 1
    if index == len(lines):
        raise TruncatedFileError(path, "the header is not followed by a blank line and data")
    if not channels:
        raise FileFormatError(path, "the header declares no 'Channel k: ...' line")
    names = [str(c["name"]) for c in channels]
    matches = matcher(aliases).match_all(names, source=path.name)
    for channel, found in zip(channels, matches, strict=True):
        channel["label"], channel["how"] = found.label, found.how
    return channels, has_digital, index + 1


def _angle_position(channels: list[dict[str, object]], path: Path) -> int:
    """The goniometer's column: the channel matched to FX, else the one in degrees."""
    by_label = [i for i, c in enumerate(channels) if c["label"] == ANGLE]
    by_unit = [i for i, c in enumerate(channels) if quantity(str(c["unit"])) == "angle"]
    found = by_label or by_unit
    if len(found) != 1:
        names = [c["name"] for c in channels]
        problem = "no goniometer channel" if not found else "several goniometer channels"
        raise MissingChannelError(
            f"{path}: {problem} among {names}: the knee angle must be labelled like "
            "'Flexo-Extension'/'FX' (or be the one channel in degrees)"
        )
    emg = [c for i, c in enumerate(channels) if i != found[0]]
    if not emg:
        raise MissingChannelError(f"{path}: the header declares no EMG channel")
    counts = {int(str(c["count"])) for c in emg}
    if len(counts) != 1:
        raise FileFormatError(path, f"EMG channels declare different counts {sorted(counts)}")
    labels = [str(c["label"]) for c in channels]
    if len(set(labels)) != len(labels):
        raise FileFormatError(path, f"channel labels repeat: {labels}")
    return found[0]


def _parse_cell(
    cell: str, line_number: int, column: int, corrupt: list[dict[str, object]]
) -> float:
    text = cell.strip()
    if not text:
        return np.nan
    try:
        value = float(text)
    except ValueError:
        if _GLUED.match(text):
            corrupt.append({"line": line_number, "column": column, "text": text})
            return np.nan
        raise ValueError(f"line {line_number}, column {column}: {text!r} is not a number") from None
    if not np.isfinite(value):
        raise ValueError(f"line {line_number}, column {column}: {text!r} is not a finite number")
    return value


def load_uci_txt(
    path: str | Path,
    *,
    goniometer: Literal["native", "logged"] = "native",
    aliases: Mapping[str, Iterable[str]] | str | Path | None = None,
) -> list[Recording]:
    """Read one DataLOG text file into an EMG Recording and a goniometer Recording.

    Channel names are matched to canonical labels by the rule of
    :mod:`myodrive.io.labels` (``'Recto Femoral'``, ``'EMG RF'`` and ``'rf'`` all give
    ``RF``); a name that matches nothing is kept as written, with a warning. The
    goniometer is the channel matched to ``FX`` (or the only one in degrees), wherever its
    column; every other channel is EMG, converted to mV when its unit is a voltage.

    Parameters
    ----------
    path
        A ``<k>N<ex>.txt`` or ``<k>A<ex>.txt`` file, in UTF-8, Windows cp1252 or Latin-1.
    goniometer
        ``"native"``: the angle at the rate it was measured (50 Hz where the header says
        it was upsampled); ``"logged"``: every logged row at 1000 Hz.
    aliases
        Extra channel aliases: a mapping canonical -> names, or a TOML file.

    Returns
    -------
    list of Recording
        ``emg`` (EMG [mV] at 1000 Hz in the file's column order, exactly the declared
        number of rows), ``goniometer`` (FX [deg]) and, when present, ``digital`` (event
        code). ``metadata["label_matches"]`` says how each header name was read.

    Raises
    ------
    FileFormatError, TruncatedFileError, MissingChannelError
        Missing or malformed header, implausible rates, non-numeric cells, rows with
        missing fields, fewer rows than declared, no goniometer channel.
    """
    if goniometer not in ("native", "logged"):
        raise ParameterError(f"goniometer must be 'native' or 'logged', got {goniometer!r}")
    file = existing_file(path)
    lines, encoding = decode_text_lines(file, ENCODINGS)  # Latin-1 reads any bytes
    channels, has_digital, first = _parse_header(lines, file, aliases)
    angle_at = _angle_position(channels, file)
    emg_at = [i for i in range(len(channels)) if i != angle_at]
    width = len(channels) + (1 if has_digital else 0)
    rows, corrupt = _read_rows(lines, first, width, emg_at, angle_at, file)
    emg_rows, angle, digital = rows
    emg_channels = [channels[i] for i in emg_at]
    declared = int(str(emg_channels[0]["count"]))
    if len(emg_rows) < declared:
        raise TruncatedFileError(file, f"{len(emg_rows)} EMG rows, the header declares {declared}")
    if len(emg_rows) > declared:
        raise FileFormatError(file, f"{len(emg_rows)} EMG rows, the header declares {declared}")
    base: dict[str, object] = {
        "source": SOURCE,
        "file": file.name,
        "encoding": encoding,
        "header_names": [c["name"] for c in channels],
        "label_matches": {str(c["name"]): [c["label"], c["how"]] for c in channels},
        "samples_sha1": hashlib.sha1("\n".join(lines[first:]).encode()).hexdigest(),
    }
    if corrupt:
        base["corrupt_cells"] = corrupt
    emg_data, units = _emg_in_mv(np.ascontiguousarray(emg_rows.T), emg_channels)
    emg = Recording(
        data=emg_data,
        fs=EMG_RATE_HZ,
        labels=tuple(str(c["label"]) for c in emg_channels),
        units=units,
        name="emg",
        metadata=base,
        missing_allowed=bool(np.isnan(emg_data).any()),
    )
    result = [emg, _goniometer(angle, channels[angle_at], goniometer, base, file)]
    if has_digital:
        result.append(
            Recording(
                data=np.asarray(digital),
                fs=EMG_RATE_HZ,
                labels=("DIG",),
                name="digital",
                metadata=base,
            )
        )
    return result


def _emg_in_mv(
    data: np.ndarray, channels: list[dict[str, object]]
) -> tuple[np.ndarray, tuple[str, ...]]:
    units = []
    for row, channel in zip(data, channels, strict=True):
        unit = str(channel["unit"])
        if quantity(unit) == "voltage":
            row[:] = convert(row, unit, "mV")
            unit = "mV"
        units.append(unit)
    return data, tuple(units)


def _full_block(split: list[list[str]], width: int) -> np.ndarray | None:
    """The leading rows with every field filled, parsed at once (None when a cell is not a
    finite number: the row-by-row reader then names it)."""
    full = 0
    for cells in split:
        if len(cells) != width or "" in cells:
            break
        full += 1
    try:
        block = np.array(split[:full], dtype=np.float64).reshape(full, width)
    except ValueError:
        return None
    return block if np.isfinite(block).all() else None


def _read_rows(
    lines: list[str], first: int, width: int, emg_at: list[int], angle_at: int, file: Path
) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], list[dict[str, object]]]:
    """EMG rows (n, channels), logged angle and digital samples, and the corrupt cells."""
    data_lines = [(first + k + 1, line) for k, line in enumerate(lines[first:]) if line.strip()]
    split = [line.split("\t") for _, line in data_lines]
    block = _full_block(split, width)
    start = 0 if block is None else block.shape[0]
    emg_rows: list[list[float]] = []
    angle: list[float] = []
    digital: list[float] = []
    corrupt: list[dict[str, object]] = []
    for position in range(start, len(split)):
        number, cells = data_lines[position][0], split[position]
        if len(cells) > width or (len(cells) < width and position < len(data_lines) - 1):
            raise FileFormatError(
                file,
                f"line {number} has {len(cells)} fields, expected {width}: a field is missing "
                "or extra (only the last row may be shorter)",
            )
        cells += [""] * (width - len(cells))
        try:
            values = [_parse_cell(c, number, i + 1, corrupt) for i, c in enumerate(cells)]
        except ValueError as exc:
            raise FileFormatError(file, str(exc)) from None
        present = [bool(cells[i].strip()) for i in emg_at]
        if all(present):
            if len(angle) > len(emg_rows) + 1:
                raise FileFormatError(file, f"line {number}: EMG resumes after angle-only rows")
            emg_rows.append([values[i] for i in emg_at])
        elif any(present):
            raise FileFormatError(file, f"line {number}: only some EMG fields are filled")
        if cells[angle_at].strip():
            angle.append(values[angle_at])
        if width > len(emg_at) + 1 and cells[-1].strip():
            digital.append(values[-1])
    head = np.empty((0, width)) if block is None else block
    emg = np.vstack(
        [head[:, emg_at], np.asarray(emg_rows, dtype=np.float64).reshape(-1, len(emg_at))]
    )
    gonio = np.concatenate([head[:, angle_at], np.asarray(angle, dtype=np.float64)])
    extra = head[:, -1] if width > len(emg_at) + 1 else np.empty(0)
    return (emg, gonio, np.concatenate([extra, np.asarray(digital, dtype=np.float64)])), corrupt


def _goniometer(
    angle: np.ndarray, channel: dict[str, object], mode: str, base: dict[str, object], file: Path
) -> Recording:
    native_hz = float(str(channel["native_hz"]))
    declared = int(str(channel["count"]))
    logged = angle
    factor = round(EMG_RATE_HZ / native_hz)
    metadata = {**base, "native_rate_hz": native_hz, "logged_rate_hz": EMG_RATE_HZ}
    if mode == "logged" or factor == 1:
        data, rate = logged, EMG_RATE_HZ
    else:
        data, rate = logged[::factor], native_hz
        metadata["decimated_from_logged_every"] = factor
    expected = declared if rate == native_hz else declared * factor
    if data.size < expected:
        raise TruncatedFileError(file, f"{data.size} angle samples, the header declares {expected}")
    if logged.size > declared * factor:
        raise FileFormatError(
            file, f"{logged.size} logged angle rows, the header declares {declared * factor}"
        )
    unit = str(channel["unit"])
    if quantity(unit) == "angle" and unit != "deg":
        data, unit = convert(data, unit, "deg"), "deg"
    return Recording(
        data=data,
        fs=rate,
        labels=(str(channel["label"]),),
        units=(unit,),
        name="goniometer",
        metadata=metadata,
        missing_allowed=bool(np.isnan(data).any()),
    )
