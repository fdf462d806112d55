"""EDF+ and BDF+ through pyedflib.

EDF+ stores 16-bit integers and BDF+ 24-bit integers per channel, scaled linearly
between a physical minimum and maximum written with at most 8 characters. A round trip
is therefore exact to the channel's resolution, ``(physical_max - physical_min) /
(digital_max - digital_min)``, which :func:`resolution` returns. Files hold whole data
records, so myodrive writes the true sample count and ``t0`` in the header's
"recording additional" field (``myodrive_n=N_t0=T``) and cuts the padding on reading.
Channels at different rates in one file
are returned as separate recordings, one per rate.

Limits of the format (refused with :class:`FileFormatError`): labels longer than 16
characters, units longer than 8, missing (NaN) samples, and rates for which no data
record duration from 0.01 s to 10 s holds a whole number of samples. The EDF header has
no room for the recording's name and metadata: the name read back is the file's stem.
"""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np
import pyedflib

from myodrive.errors import EmptyFileError, FileFormatError
from myodrive.io._common import existing_file, quiet_stdout
from myodrive.io.edf_check import EdfHeader, read_header
from myodrive.recording import Recording

_DIGITAL = {"edf": (-32768, 32767), "bdf": (-8388608, 8388607)}
_RECORD_DURATIONS_S = (1.0, 0.5, 0.25, 0.2, 0.1, 0.05, 0.04, 0.02, 0.01, 2.0, 4.0, 5.0, 10.0)
_TAG = re.compile(r"myodrive_n=(?P<n>\d+)_t0=(?P<t0>[-+0-9.eE]+)")


def _outward(value: float, upward: bool) -> float:
    """``value`` rounded away from the data to a number that fits EDF's 8 characters."""
    for decimals in range(7, -1, -1):
        scale = 10.0**decimals
        rounded = (math.ceil if upward else math.floor)(value * scale) / scale
        text = f"{rounded:.{decimals}f}"
        if len(text) <= 8:
            return float(text)
    raise ValueError(f"{value} does not fit in 8 characters")


def physical_range(samples: np.ndarray) -> tuple[float, float]:
    """(physical_min, physical_max) written for ``samples``: 8-character bounds around them."""
    low, high = float(np.min(samples)), float(np.max(samples))
    if high - low < 1e-9 * max(1.0, abs(high)):
        low, high = low - 1.0, high + 1.0
    return _outward(low, upward=False), _outward(high, upward=True)


def resolution(samples: np.ndarray, kind: str = "edf") -> float:
    """Quantisation step [channel unit] of ``samples`` written as EDF+ or BDF+."""
    low, high = physical_range(samples)
    dmin, dmax = _DIGITAL[kind]
    return (high - low) / (dmax - dmin)


def _record_duration(fs: float, path: Path) -> float:
    for duration in _RECORD_DURATIONS_S:
        per_record = fs * duration
        if abs(per_record - round(per_record)) < 1e-9 * per_record and round(per_record) >= 1:
            return duration
    raise FileFormatError(
        path, f"{fs} Hz gives no whole number of samples per EDF data record; use HDF5"
    )


def write_edf(recordings: list[Recording], path: str | Path, kind: str = "edf") -> Path:
    """Write one Recording as EDF+ (``kind="edf"``) or BDF+ (``kind="bdf"``)."""
    file = Path(path)
    if len(recordings) != 1:
        raise FileFormatError(file, f"write one recording to EDF, got {len(recordings)}")
    rec = recordings[0]
    if np.isnan(rec.data).any():
        raise FileFormatError(file, "EDF cannot store missing (NaN) samples")
    for label, unit in zip(rec.labels, rec.units, strict=True):
        if len(label) > 16 or len(unit) > 8:
            raise FileFormatError(
                file,
                f"channel {label!r} [{unit}]: EDF allows 16-character labels, 8-character units",
            )
    duration = _record_duration(rec.fs, file)
    dmin, dmax = _DIGITAL[kind]
    file_type = pyedflib.FILETYPE_EDFPLUS if kind == "edf" else pyedflib.FILETYPE_BDFPLUS
    writer = pyedflib.EdfWriter(str(file), rec.n_channels, file_type=file_type)
    try:
        with warnings.catch_warnings():
            # The duration is chosen to hold a whole number of samples: no rate changes.
            warnings.filterwarnings("ignore", message="Forcing a specific record_duration")
            writer.setDatarecordDuration(duration)
        writer.setRecordingAdditional(f"myodrive_n={rec.n_samples}_t0={rec.t0!r}")
        headers: list[dict[str, str | int | float | None]] = []
        for row, label, unit in zip(rec.data, rec.labels, rec.units, strict=True):
            low, high = physical_range(row)
            headers.append(
                {
                    "label": label,
                    "dimension": unit,
                    "sample_frequency": rec.fs,
                    "physical_min": low,
                    "physical_max": high,
                    "digital_min": dmin,
                    "digital_max": dmax,
                }
            )
        writer.setSignalHeaders(headers)
        per_record = round(rec.fs * duration)
        padded = math.ceil(rec.n_samples / per_record) * per_record
        data = np.pad(rec.data, ((0, 0), (0, padded - rec.n_samples)), mode="edge")
        writer.writeSamples(list(np.ascontiguousarray(data)))
    finally:
        writer.close()
    return file


def _tagged_length(tag: re.Match[str] | None, available: int, per_record: int, file: Path) -> int:
    """The sample count of myodrive's tag, checked against the records the file holds."""
    if tag is None:
        return available
    stated = int(tag.group("n"))
    if not available - per_record < stated <= available:
        raise FileFormatError(
            file,
            f"the header's sample count (myodrive_n={stated}) disagrees with its "
            f"{available // per_record} data records of {per_record} samples",
        )
    return stated


def _tagged_t0(tag: re.Match[str] | None, file: Path) -> float:
    """The start time [s] myodrive wrote in the "recording" field (0 without a tag)."""
    if tag is None:
        return 0.0
    try:
        t0 = float(tag.group("t0"))
    except ValueError:
        t0 = math.nan
    if not math.isfinite(t0):
        raise FileFormatError(file, f"the recording field's t0 {tag.group('t0')!r} is no time")
    return t0


def read_edf(path: str | Path) -> list[Recording]:
    """Read an EDF(+) or BDF(+) file: one Recording per sampling rate.

    The header is checked first (:func:`myodrive.io.edf_check.read_header`): the data
    records it declares must fill the file exactly, and the sample count myodrive writes
    in the "recording" field must fall in the last record.

    Raises
    ------
    TruncatedFileError
        The file ends before the declared data records.
    FileFormatError
        A malformed header, more data than declared, a sample count that disagrees.
    EmptyFileError
        No data record or no signal.
    """
    file = existing_file(path)
    header = read_header(file)
    try:
        with quiet_stdout():
            reader = pyedflib.EdfReader(str(file))
    except OSError as exc:
        raise FileFormatError(file, f"not a readable EDF/BDF file ({exc})") from exc
    try:
        with quiet_stdout():
            return _read_open(file, reader, header)
    finally:
        reader.close()


def _read_open(file: Path, reader: pyedflib.EdfReader, header: EdfHeader) -> list[Recording]:
    tag = _TAG.search(header.recording)
    _, _, texts = reader.readAnnotations()
    rates = reader.getSampleFrequencies()
    if len(rates) == 0:
        raise EmptyFileError(file, "the file holds annotations and no signal")
    signal_records = [
        n for n, note in zip(header.samples_per_record, header.annotation, strict=True) if not note
    ]
    if len(rates) != len(signal_records):
        raise FileFormatError(
            file,
            f"{len(signal_records)} signals besides annotations in the header, but "
            f"{len(rates)} read: an 'EDF Annotations' signal in a file not marked EDF+ "
            "('EDF+C' or 'EDF+D' in the reserved header field)",
        )
    groups: dict[float, list[int]] = {}
    for index, rate in enumerate(rates):
        groups.setdefault(float(rate), []).append(index)
    recordings = []
    for number, (rate, channels) in enumerate(sorted(groups.items(), reverse=True)):
        rows = [reader.readSignal(i) for i in channels]
        per_record = signal_records[channels[0]]
        expected = header.n_records * per_record
        if any(len(r) != expected for r in rows):
            raise FileFormatError(file, f"a signal at {rate} Hz does not fill its data records")
        length = _tagged_length(tag if len(groups) == 1 else None, expected, per_record, file)
        name = file.stem
        recordings.append(
            Recording(
                data=np.vstack([r[:length] for r in rows]),
                fs=rate,
                labels=tuple(reader.getLabel(i).strip() for i in channels),
                units=tuple(reader.getPhysicalDimension(i).strip() for i in channels),
                t0=_tagged_t0(tag, file),
                name=name if len(groups) == 1 else f"{name}@{rate:g}Hz#{number}",
                metadata={"annotations": [str(t) for t in texts]},
            )
        )
    return recordings
