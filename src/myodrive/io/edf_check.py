"""The EDF/BDF header read with plain Python and checked against the file's size, before
the file is handed to pyedflib.

Header (ASCII, space padded): 256 bytes of fixed fields (version 8, patient 80,
recording 80, start date 8, start time 8, header bytes 8, reserved 44, number of data
records 8, record duration [s] 8, number of signals ns 4), then ns x 256 bytes of signal
fields (label 16, transducer 80, physical dimension 8, physical min 8, physical max 8,
digital min 8, digital max 8, prefiltering 80, samples per record 8, reserved 32),
stored field by field. The data records follow: 2 bytes per sample in EDF, 3 in BDF.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from myodrive.errors import EmptyFileError, FileFormatError, TruncatedFileError

MAX_SIGNALS = 4096
_SIGNAL_FIELDS = (16, 80, 8, 8, 8, 8, 8, 80, 8, 32)


@dataclass(frozen=True)
class EdfHeader:
    """What the checks found in an EDF/BDF header.

    Attributes
    ----------
    n_records
        Number of data records the header declares (and the file holds).
    record_s
        Duration of one data record [s].
    samples_per_record
        Samples of each signal per data record, annotation signals included.
    annotation
        True for each EDF+/BDF+ annotation signal.
    recording
        The 80-character "recording" field (EDF+ keeps free text at its end).
    """

    n_records: int
    record_s: float
    samples_per_record: tuple[int, ...]
    annotation: tuple[bool, ...]
    recording: str


def _field(blob: bytes, start: int, width: int, file: Path, what: str) -> str:
    raw = blob[start : start + width]
    if any(byte < 32 or byte > 126 for byte in raw):
        raise FileFormatError(file, f"EDF header field {what!r} holds non-ASCII bytes")
    return raw.decode("ascii").strip()


def _integer(text: str, file: Path, what: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise FileFormatError(
            file, f"EDF header field {what!r} = {text!r} is not an integer"
        ) from None


def _real(text: str, file: Path, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise FileFormatError(
            file, f"EDF header field {what!r} = {text!r} is not a number"
        ) from None
    if value != value or value in (float("inf"), float("-inf")):
        raise FileFormatError(file, f"EDF header field {what!r} = {text!r} is not finite")
    return value


def read_header(file: Path) -> EdfHeader:
    """Parse and check the header of an EDF(+) or BDF(+) file.

    Raises
    ------
    FileFormatError
        A field that is not a number where one is required, inconsistent sizes, or data
        records that do not add up to the file's size (more data than the header declares).
    TruncatedFileError
        The file ends before the header or before the data records the header declares.
    EmptyFileError
        The header declares no data record or no signal.
    """
    size = file.stat().st_size
    with file.open("rb") as handle:
        fixed = handle.read(256)
        if len(fixed) < 256:
            raise TruncatedFileError(file, f"{size} bytes: shorter than an EDF header (256)")
        bdf = fixed[:8] == b"\xffBIOSEMI"
        if not bdf and _field(fixed, 0, 8, file, "version") != "0":
            raise FileFormatError(file, "not an EDF/BDF file (the version field is not '0')")
        header_bytes = _integer(_field(fixed, 184, 8, file, "header bytes"), file, "header bytes")
        n_records = _integer(_field(fixed, 236, 8, file, "data records"), file, "data records")
        record_s = _real(_field(fixed, 244, 8, file, "record duration"), file, "record duration")
        ns = _integer(_field(fixed, 252, 4, file, "signals"), file, "signals")
        if not 1 <= ns <= MAX_SIGNALS:
            raise (EmptyFileError if ns == 0 else FileFormatError)(
                file, f"the EDF header declares {ns} signals (1..{MAX_SIGNALS} are read)"
            )
        if header_bytes != 256 * (ns + 1):
            raise FileFormatError(
                file, f"the EDF header declares {header_bytes} header bytes for {ns} signals"
            )
        signals = handle.read(256 * ns)
    if len(signals) < 256 * ns:
        raise TruncatedFileError(file, "the file ends inside the EDF signal headers")
    columns: list[list[str]] = []
    offset = 0
    for number, width in enumerate(_SIGNAL_FIELDS):
        where = f"signal field {number + 1}"
        columns.append([_field(signals, offset + k * width, width, file, where) for k in range(ns)])
        offset += ns * width
    labels = columns[0]
    annotation = tuple(label in ("EDF Annotations", "BDF Annotations") for label in labels)
    per_record = tuple(_integer(text, file, "samples per record") for text in columns[8])
    for k in range(ns):
        if not 1 <= per_record[k] <= 10**8:
            raise FileFormatError(file, f"signal {k + 1}: {per_record[k]} samples per record")
        if annotation[k]:
            continue
        phys = [_real(columns[c][k], file, "physical range") for c in (3, 4)]
        digital = [_integer(columns[c][k], file, "digital range") for c in (5, 6)]
        if phys[0] == phys[1] or digital[0] >= digital[1]:
            raise FileFormatError(
                file, f"signal {k + 1} ({labels[k]!r}): empty physical or digital range"
            )
    if not record_s > 0 and not all(annotation):
        raise FileFormatError(file, f"data record duration {record_s} s must be > 0")
    record_bytes = (3 if bdf else 2) * sum(per_record)
    data_bytes = size - header_bytes
    if n_records == -1:
        raise FileFormatError(file, "the EDF header leaves the number of data records unset (-1)")
    if n_records < 0:
        raise FileFormatError(file, f"the EDF header declares {n_records} data records")
    if n_records == 0:
        raise EmptyFileError(file, "the EDF header declares no data record")
    declared = n_records * record_bytes
    if data_bytes < declared:
        raise TruncatedFileError(
            file,
            f"{data_bytes} bytes of data records, the header declares {n_records} records of "
            f"{record_bytes} bytes (the file is cut off)",
        )
    if data_bytes > declared:
        raise FileFormatError(
            file,
            f"{data_bytes} bytes of data records, but the header declares {n_records} records "
            f"of {record_bytes} bytes ({data_bytes / record_bytes:g} records in the file)",
        )
    return EdfHeader(
        n_records=n_records,
        record_s=record_s,
        samples_per_record=per_record,
        annotation=annotation,
        recording=_field(fixed, 88, 80, file, "recording"),
    )
