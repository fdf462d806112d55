"""myodrive's CSV format: optional ``# key = value`` lines, a header row, one row per sample.

Example::

    # myodrive-csv 1
    # fs_hz = 1000.0
    # t0_s = 0.0
    # name = "trial 1"
    # metadata = {"subject": "S01"}
    time_s,RF [mV],BF [mV]
    0,0.0007,-0.0083
    0.001,-0.0008,-0.0038

The sampling rate comes from the ``fs_hz`` comment, else from a uniform ``time_s``
column, else from the ``fs`` argument; if none gives one the file is refused. Numbers are
written with 17 significant digits, so a round trip is exact.
"""

from __future__ import annotations

import json
import math
import re
from decimal import Decimal, InvalidOperation
from pathlib import Path
from typing import Any

import numpy as np

from myodrive.errors import (
    EmptyFileError,
    FileFormatError,
    NonFiniteDataError,
    SamplingRateError,
    TimeColumnError,
    TruncatedFileError,
)
from myodrive.io._common import existing_file, read_text_lines
from myodrive.recording import Recording, check_sampling_rate

_TIME_NAMES = {"time_s", "time [s]", "time", "t"}
_LABEL_UNIT = re.compile(r"^(?P<label>.*?)\s*\[(?P<unit>[^\]]*)\]\s*$")
_KEY_VALUE = re.compile(r"^#\s*(?P<key>[A-Za-z_][A-Za-z0-9_]*)\s*=\s*(?P<value>.*)$")


def _parse_comments(lines: list[str], path: Path) -> tuple[dict[str, Any], int]:
    settings: dict[str, Any] = {}
    index = 0
    while index < len(lines) and (lines[index].startswith("#") or not lines[index].strip()):
        match = _KEY_VALUE.match(lines[index].strip())
        if match:
            raw = match.group("value").strip()
            try:
                settings[match.group("key")] = json.loads(raw)
            except json.JSONDecodeError:
                settings[match.group("key")] = raw
        index += 1
    if index == len(lines):
        raise FileFormatError(path, "no header row and no data after the comments")
    return settings, index


def _split_header(header: str, path: Path) -> list[str]:
    cells = [cell.strip() for cell in header.split(",")]
    numeric = 0
    for cell in cells:
        try:
            float(cell)
            numeric += 1
        except ValueError:
            pass
    if numeric == len(cells):
        raise FileFormatError(
            path, "missing header row: the first line holds numbers, not channel names"
        )
    return cells


def _parse_rows(lines: list[str], first: int, n_columns: int, path: Path) -> np.ndarray:
    rows = [line for line in lines[first:]]
    while rows and not rows[-1].strip():
        rows.pop()
    if not rows:
        raise EmptyFileError(path, "a header row but no data rows")
    values = np.empty((len(rows), n_columns), dtype=np.float64)
    for offset, line in enumerate(rows):
        line_number = first + offset + 1
        cells = line.split(",")
        if len(cells) != n_columns:
            error = TruncatedFileError if offset == len(rows) - 1 else FileFormatError
            raise error(
                path,
                f"line {line_number} has {len(cells)} fields, the header has {n_columns}"
                + (" (the file looks cut off)" if error is TruncatedFileError else ""),
            )
        try:
            values[offset] = [float(cell) for cell in cells]
        except ValueError:
            bad = next(c for c in cells if not _is_number(c))
            raise FileFormatError(
                path,
                f"line {line_number}, column {cells.index(bad) + 1}: {bad.strip()!r} "
                "is not a number",
            ) from None
    return values


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _rate_from_time(time: np.ndarray, path: Path) -> float:
    if time.size < 2:
        raise SamplingRateError(f"{path}: one sample and no fs_hz line: the rate is unknown")
    steps = np.diff(time)
    period = float(np.median(steps))
    if period <= 0 or np.max(np.abs(steps - period)) > 1e-6 * max(period, 1e-12) + 1e-9:
        raise SamplingRateError(f"{path}: the time column is not uniformly sampled; resample first")
    return 1.0 / period


def _setting_number(settings: dict[str, Any], key: str, default: float, path: Path) -> float:
    value = settings.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise FileFormatError(path, f"the {key} line holds {value!r}, not a number")
    if not np.isfinite(value):
        raise FileFormatError(path, f"the {key} line holds {value!r}, not a finite number")
    return float(value)


def _printed_quantum(cell: str) -> float:
    """Place value [s] of the last printed digit of a time cell (``"0.125"`` -> 0.001)."""
    try:
        exponent = Decimal(cell.strip()).as_tuple().exponent
    except InvalidOperation:
        return 0.0
    if not isinstance(exponent, int):
        return 0.0
    return 10.0**exponent if exponent < 300 else math.inf  # "0E+500" is 0 with no precision


def _check_time(
    cells: list[str], time: np.ndarray, rate: float, t0: float, path: Path, first_line: int
) -> None:
    """Refuse a time column that is not ``t0 + k / rate``, to its printed precision.

    Each time value may differ from ``t0 + k / rate`` by half its last printed digit
    (plus float rounding): a deleted, repeated or swapped row moves it by a whole period.
    """
    expected = t0 + np.arange(time.size, dtype=np.float64) / rate
    quantum = np.array([_printed_quantum(cell) for cell in cells])
    if not np.isfinite(quantum).all():
        row = int(np.flatnonzero(~np.isfinite(quantum))[0])
        raise TimeColumnError(
            path, f"line {first_line + row}: time {cells[row].strip()!r} has no usable precision"
        )
    tolerance = 0.5 * quantum + 1e-12 * np.maximum(np.abs(expected), 1.0 / rate)
    bad = np.flatnonzero(~(np.abs(time - expected) <= tolerance))
    if bad.size:
        row = int(bad[0])
        raise TimeColumnError(
            path,
            f"line {first_line + row}: time {cells[row].strip()} s, but sample {row} at "
            f"{rate} Hz from {t0} s is at {expected[row]!r} s: rows are missing, repeated "
            "or out of order",
        )


def read_csv(
    path: str | Path, *, fs: float | None = None, allow_missing: bool = False
) -> list[Recording]:
    """Read a CSV file with a header row into one :class:`Recording`.

    Parameters
    ----------
    path
        The file.
    fs
        Sampling rate [Hz] for files that state none (no ``fs_hz`` line, no time column).
    allow_missing
        Accept ``nan`` cells as reported missing samples; inf is always refused.

    Raises
    ------
    FileFormatError, TruncatedFileError, EmptyFileError
        Malformed content (the message names the line and column).
    SamplingRateError
        No rate can be found, or the file's rate and ``fs`` disagree.
    NonFiniteDataError
        NaN (without ``allow_missing``) or inf in the data.
    """
    file = existing_file(path)
    lines = read_text_lines(file)
    settings, header_index = _parse_comments(lines, file)
    columns = _split_header(lines[header_index], file)
    values = _parse_rows(lines, header_index + 1, len(columns), file)
    time_column = columns[0].lower() in _TIME_NAMES
    rate = settings.get("fs_hz")
    if rate is None and time_column:
        rate = _rate_from_time(values[:, 0], file)
    if rate is None:
        if fs is None:
            raise SamplingRateError(
                f"{file}: no fs_hz line and no time column; pass the sampling rate (--fs)"
            )
        rate = fs
    rate = check_sampling_rate(rate, f"{file}: sampling rate")
    if fs is not None and abs(check_sampling_rate(fs) - rate) > 1e-9 * rate:
        raise SamplingRateError(f"{file}: the file says {rate} Hz but fs={fs} Hz was given")
    data = values[:, 1:] if time_column else values
    names = columns[1:] if time_column else columns
    if not names:
        raise EmptyFileError(file, "a time column and no channel")
    t0 = _setting_number(settings, "t0_s", values[0, 0] if time_column else 0.0, file)
    metadata = settings.get("metadata") or {}
    if not isinstance(metadata, dict):
        raise FileFormatError(file, "the metadata line is not a JSON object")
    if time_column and "fs_hz" in settings:
        cells = [line.split(",", 1)[0] for line in lines[header_index + 1 :]]
        _check_time(cells[: len(values)], values[:, 0], rate, t0, file, header_index + 2)
    labels, units = [], []
    for name in names:
        match = _LABEL_UNIT.match(name)
        labels.append(match.group("label") if match else name)
        units.append(match.group("unit") if match else "")
    bad = np.argwhere(~np.isfinite(data))
    if bad.size and (np.isinf(data).any() or not allow_missing):
        row, col = bad[0]
        raise NonFiniteDataError(
            f"{file}: line {header_index + 2 + row}, channel {labels[col]!r}: "
            f"{data[row, col]} is not a finite number"
        )
    return [
        Recording(
            data=data.T,
            fs=rate,
            labels=tuple(labels),
            units=tuple(units),
            t0=t0,
            name=str(settings.get("name", file.stem)),
            metadata=metadata,
            missing_allowed=allow_missing,
        )
    ]


def write_csv(recordings: list[Recording], path: str | Path) -> Path:
    """Write one Recording as CSV with exact (17-digit) numbers; returns the path."""
    if len(recordings) != 1:
        raise FileFormatError(
            path, f"CSV holds one recording, got {len(recordings)}; write HDF5 for several"
        )
    rec = recordings[0]
    file = Path(path)
    header = [
        "# myodrive-csv 1",
        f"# fs_hz = {rec.fs!r}",
        f"# t0_s = {rec.t0!r}",
        f"# name = {json.dumps(rec.name)}",
        f"# metadata = {json.dumps(dict(rec.metadata), default=str)}",
        ",".join(
            ["time_s"]
            + [f"{lab} [{unit}]" for lab, unit in zip(rec.labels, rec.units, strict=True)]
        ),
    ]
    table = np.vstack([rec.times(), rec.data]).T
    with file.open("w", encoding="utf-8", newline="\n") as handle:
        handle.write("\n".join(header) + "\n")
        np.savetxt(handle, table, delimiter=",", fmt="%.17g")
    return file
