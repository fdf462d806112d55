"""Loader for the UCI "EMG Dataset in Lower Limb" text files (Sanchez & Sotelo, CC BY 4.0).

Biometrics DataLOG MWX8 export: a header of ``File Name:`` and one ``Channel k: 'NAME', N
values, engineering units: U, ...`` line per channel (optionally a ``Digitals combined``
line), a blank line, then tab-separated rows: RF, BF, VM, ST [mV] and FX knee angle [deg],
optionally a 6th digital event column. EMG is sampled at 1000 Hz.

Quirks handled (see the data set's README):

- CRLF, bare CR or LF line ends; channel numbering that does not start at 1;
- Spanish channel names in the A files, mapped to the English labels;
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
from pathlib import Path
from typing import Literal

import numpy as np

from myodrive.errors import FileFormatError, ParameterError, TruncatedFileError
from myodrive.io._common import existing_file, read_text_lines
from myodrive.recording import Recording

EMG_RATE_HZ = 1000.0
SOURCE = "UCI EMG Dataset in Lower Limb (Sanchez & Sotelo), CC BY 4.0"

CHANNEL_NAMES = {
    "RF": "RF",
    "BF": "BF",
    "VM": "VM",
    "ST": "ST",
    "FX": "FX",
    "Recto Femoral": "RF",
    "Biceps Femoral": "BF",
    "Vasto Medial": "VM",
    "EMG Semitendinoso": "ST",
    "Semitendinoso": "ST",
    "Flexo-Extension": "FX",
    "Flexo-Extensión": "FX",
}
EMG_LABELS = ("RF", "BF", "VM", "ST")
_CHANNEL_LINE = re.compile(
    r"^Channel\s+(?P<number>\d+):\s*'(?P<name>[^']*)',\s*(?P<count>\d+)\s+values,\s*"
    r"engineering units:\s*(?P<unit>[^,]*)(?P<rest>.*)$"
)
_UPSAMPLED = re.compile(r"extrapolated from (?P<src>\d+(?:\.\d+)?) to (?P<dst>\d+(?:\.\d+)?)")
_GLUED = re.compile(r"^\s*(-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)[A-Za-z]+\s*$")


def looks_like_uci(path: Path) -> bool:
    """True when the file starts with the DataLOG export's ``File Name:`` line."""
    with path.open("rb") as handle:
        return handle.read(10).startswith(b"File Name:")


def _parse_header(lines: list[str], path: Path) -> tuple[list[dict[str, object]], bool, int]:
    if not lines[0].startswith("File Name:"):
        raise FileFormatError(path, "missing header: the first line is not 'File Name: ...'")
    channels: list[dict[str, object]] = []
    has_digital = False
    index = 1
    while index < len(lines) and lines[index].strip():
        line = lines[index].strip()
        match = _CHANNEL_LINE.match(line)
        if match:
            name = match.group("name").strip()
            if name not in CHANNEL_NAMES:
                raise FileFormatError(path, f"line {index + 1}: unknown channel name {name!r}")
            upsampled = _UPSAMPLED.search(match.group("rest"))
            channels.append(
                {
                    "label": CHANNEL_NAMES[name],
                    "name": name,
                    "count": int(match.group("count")),
                    "unit": match.group("unit").strip(),
                    "native_hz": float(upsampled.group("src")) if upsampled else EMG_RATE_HZ,
                }
            )
        elif line.startswith("Digitals combined"):
            has_digital = True
        else:
            raise FileFormatError(path, f"line {index + 1}: unexpected header line {line[:60]!r}")
        index += 1
    if index == len(lines):
        raise TruncatedFileError(path, "the header is not followed by a blank line and data")
    labels = [str(c["label"]) for c in channels]
    if labels != [*EMG_LABELS, "FX"]:
        raise FileFormatError(path, f"expected channels RF, BF, VM, ST, FX, found {labels}")
    return channels, has_digital, index + 1


def _parse_cell(
    cell: str, line_number: int, column: int, corrupt: list[dict[str, object]]
) -> float:
    text = cell.strip()
    if not text:
        return np.nan
    try:
        return float(text)
    except ValueError:
        pass
    if _GLUED.match(text):
        corrupt.append({"line": line_number, "column": column, "text": text})
        return np.nan
    raise ValueError(f"line {line_number}, column {column}: {text!r} is not a number")


def load_uci_txt(
    path: str | Path, *, goniometer: Literal["native", "logged"] = "native"
) -> list[Recording]:
    """Read one DataLOG text file into an EMG Recording and a goniometer Recording.

    Parameters
    ----------
    path
        A ``<k>N<ex>.txt`` or ``<k>A<ex>.txt`` file.
    goniometer
        ``"native"``: the angle at the rate it was measured (50 Hz where the header says
        it was upsampled); ``"logged"``: every logged row at 1000 Hz.

    Returns
    -------
    list of Recording
        ``emg`` (RF, BF, VM, ST [mV] at 1000 Hz, exactly the declared number of rows),
        ``goniometer`` (FX [deg]) and, when present, ``digital`` (event code).

    Raises
    ------
    FileFormatError, TruncatedFileError
        Missing or malformed header, non-numeric cells, fewer rows than declared.
    """
    if goniometer not in ("native", "logged"):
        raise ParameterError(f"goniometer must be 'native' or 'logged', got {goniometer!r}")
    file = existing_file(path)
    lines = read_text_lines(file, encoding="latin-1")
    channels, has_digital, first = _parse_header(lines, file)
    width = 6 if has_digital else 5
    emg_rows: list[list[float]] = []
    angle: list[float] = []
    digital: list[float] = []
    corrupt: list[dict[str, object]] = []
    for offset, line in enumerate(lines[first:]):
        if not line.strip():
            continue
        number = first + offset + 1
        cells = line.split("\t")
        if len(cells) > width:
            raise FileFormatError(file, f"line {number} has {len(cells)} fields, expected {width}")
        cells += [""] * (width - len(cells))
        try:
            values = [_parse_cell(c, number, i + 1, corrupt) for i, c in enumerate(cells)]
        except ValueError as exc:
            raise FileFormatError(file, str(exc)) from None
        present = [bool(c.strip()) for c in cells[:4]]
        if all(present):
            if len(angle) > len(emg_rows) + 1:
                raise FileFormatError(file, f"line {number}: EMG resumes after angle-only rows")
            emg_rows.append(values[:4])
        elif any(present):
            raise FileFormatError(file, f"line {number}: only some EMG fields are filled")
        if cells[4].strip():
            angle.append(values[4])
        if has_digital and cells[5].strip():
            digital.append(values[5])
    declared = int(str(channels[0]["count"]))
    if len(emg_rows) < declared:
        raise TruncatedFileError(file, f"{len(emg_rows)} EMG rows, the header declares {declared}")
    if len(emg_rows) > declared:
        raise FileFormatError(file, f"{len(emg_rows)} EMG rows, the header declares {declared}")
    base: dict[str, object] = {
        "source": SOURCE,
        "file": file.name,
        "header_names": [c["name"] for c in channels],
        "samples_sha1": hashlib.sha1("\n".join(lines[first:]).encode()).hexdigest(),
    }
    if corrupt:
        base["corrupt_cells"] = corrupt
    emg_data = np.asarray(emg_rows, dtype=np.float64).T
    emg = Recording(
        data=emg_data,
        fs=EMG_RATE_HZ,
        labels=EMG_LABELS,
        units=tuple(str(c["unit"]) for c in channels[:4]),
        name="emg",
        metadata=base,
        missing_allowed=bool(np.isnan(emg_data).any()),
    )
    return [
        emg,
        _goniometer(angle, channels[4], goniometer, base, file),
        *(
            [
                Recording(
                    data=np.asarray(digital),
                    fs=EMG_RATE_HZ,
                    labels=("DIG",),
                    name="digital",
                    metadata=base,
                )
            ]
            if has_digital
            else []
        ),
    ]


def _goniometer(
    angle: list[float], channel: dict[str, object], mode: str, base: dict[str, object], file: Path
) -> Recording:
    native_hz = float(str(channel["native_hz"]))
    declared = int(str(channel["count"]))
    logged = np.asarray(angle, dtype=np.float64)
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
    return Recording(
        data=data,
        fs=rate,
        labels=("FX",),
        units=(str(channel["unit"]),),
        name="goniometer",
        metadata=metadata,
        missing_allowed=bool(np.isnan(data).any()),
    )
