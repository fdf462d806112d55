"""C3D analog channels through ezc3d.

C3D is the motion-capture format; myodrive reads and writes its *analog* channels (EMG,
force plates, goniometers), which C3D stores at one analog rate. The 3-D points, if any,
are not read. ezc3d stores analog samples as 32-bit floats, so a round trip is exact to
float32 resolution (relative error <= 2**-24 per sample).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import ezc3d
import numpy as np

from myodrive.errors import EmptyFileError, FileFormatError
from myodrive.io._common import existing_file
from myodrive.io.c3d_check import check_c3d
from myodrive.recording import Recording

FLOAT32_RELATIVE_RESOLUTION = 2.0**-24


def write_c3d(recordings: list[Recording], path: str | Path) -> Path:
    """Write one Recording as the analog channels of a C3D file; returns the path.

    The point rate is set equal to the analog rate (one analog sample per frame) and
    no points are written; ``t0``, the name and the metadata go to a ``MYODRIVE``
    parameter group.
    """
    file = Path(path)
    if len(recordings) != 1:
        raise FileFormatError(file, f"C3D holds one analog rate, got {len(recordings)} recordings")
    rec = recordings[0]
    if rec.missing_allowed and np.isnan(rec.data).any():
        raise FileFormatError(file, "C3D analog channels cannot store missing (NaN) samples")
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [rec.fs]
    c3d["parameters"]["ANALOG"]["RATE"]["value"] = [rec.fs]
    c3d["parameters"]["ANALOG"]["LABELS"]["value"] = tuple(rec.labels)
    c3d["parameters"]["ANALOG"]["UNITS"]["value"] = tuple(rec.units)
    c3d.add_parameter("MYODRIVE", "T0_S", [rec.t0])
    c3d.add_parameter("MYODRIVE", "NAME", [rec.name])
    c3d.add_parameter("MYODRIVE", "METADATA", [json.dumps(dict(rec.metadata), default=str)])
    c3d["data"]["points"] = np.zeros((4, 0, rec.n_samples))
    c3d["data"]["analogs"] = rec.data.reshape(1, rec.n_channels, rec.n_samples)
    c3d.write(str(file))
    return file


def _parameter(params: dict[str, Any], group: str, name: str, default: object) -> object:
    try:
        value = params[group][name]["value"]
    except KeyError:
        return default
    return value[0] if len(value) else default


def read_c3d(path: str | Path) -> list[Recording]:
    """Read the analog channels of a C3D file as one Recording at the analog rate.

    The header and parameter section are checked first (:func:`check_c3d`), so a damaged
    file is refused before ezc3d reads it.

    Raises
    ------
    TruncatedFileError
        The file ends before its declared parameters or frames.
    EmptyFileError
        No analog channel.
    FileFormatError
        Any other damage or inconsistency.
    """
    file = existing_file(path)
    check_c3d(file)
    try:
        c3d = ezc3d.c3d(str(file))
    except (OSError, RuntimeError, ValueError, IndexError, MemoryError) as exc:
        raise FileFormatError(file, f"not a readable C3D file ({exc})") from exc
    analogs = np.asarray(c3d["data"]["analogs"], dtype=np.float64)
    if analogs.size == 0:
        raise EmptyFileError(file, "the C3D file has no analog channels")
    params = c3d["parameters"]
    data = analogs.reshape(analogs.shape[-2], analogs.shape[-1])
    try:
        labels = [str(label).strip() for label in params["ANALOG"]["LABELS"]["value"]]
        units = list(params["ANALOG"].get("UNITS", {}).get("value", [""] * len(labels)))
        units = [str(u).strip() for u in units] + [""] * (len(labels) - len(units))
        rate = float(params["ANALOG"]["RATE"]["value"][0])
        metadata = json.loads(str(_parameter(params, "MYODRIVE", "METADATA", "{}")) or "{}")
        t0 = float(str(_parameter(params, "MYODRIVE", "T0_S", 0.0)))
    except (KeyError, IndexError, ValueError, TypeError) as exc:
        raise FileFormatError(file, f"C3D parameters unreadable ({exc})") from exc
    if not isinstance(metadata, dict):
        raise FileFormatError(file, "C3D parameter MYODRIVE:METADATA is not a JSON object")
    return [
        Recording(
            data=data[: len(labels)],
            fs=rate,
            labels=tuple(labels[: data.shape[0]]),
            units=tuple(units[: min(len(labels), data.shape[0])]),
            t0=t0,
            name=str(_parameter(params, "MYODRIVE", "NAME", file.stem)),
            metadata=metadata,
        )
    ]
