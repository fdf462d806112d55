"""C3D analog channels through ezc3d.

C3D is the motion-capture format; myodrive reads and writes its *analog* channels (EMG,
force plates, goniometers), which C3D stores at one analog rate. The 3-D points, if any,
are not read. ezc3d stores analog samples as 32-bit floats, so a round trip is exact to
float32 resolution (relative error <= 2**-24 per sample).
"""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import ezc3d
import numpy as np

from myodrive.errors import FileFormatError, TruncatedFileError
from myodrive.io._common import existing_file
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


def _check_complete(file: Path) -> None:
    """Refuse a C3D file shorter than its header's frame count (ezc3d reads what is there).

    Header words (16-bit, 1-based): 1 parameter block, 2 points, 3 analog samples per
    frame, 4-5 first and last frame, 7-8 scale (< 0: float data), 9 data start block.
    Only little-endian files with fewer than 65535 frames are checked; longer files keep
    their true count elsewhere.
    """
    blob = file.read_bytes()
    if len(blob) < 512:
        raise TruncatedFileError(file, f"{len(blob)} bytes: shorter than a C3D header block")
    parameter_block = blob[0]
    if len(blob) < parameter_block * 512 or blob[(parameter_block - 1) * 512 + 3] not in (84, 85):
        return
    points, analogs, first, last = struct.unpack_from("<HHHH", blob, 2)
    (scale,) = struct.unpack_from("<f", blob, 12)
    (data_start,) = struct.unpack_from("<H", blob, 16)
    if last >= 65535 or last < first:
        return
    word = 4 if scale < 0 else 2
    expected = (data_start - 1) * 512 + (last - first + 1) * (4 * points + analogs) * word
    if len(blob) < expected:
        raise TruncatedFileError(
            file, f"{len(blob)} bytes, the header's {last - first + 1} frames need {expected}"
        )


def read_c3d(path: str | Path) -> list[Recording]:
    """Read the analog channels of a C3D file as one Recording at the analog rate."""
    file = existing_file(path)
    _check_complete(file)
    try:
        c3d = ezc3d.c3d(str(file))
    except (OSError, RuntimeError, ValueError) as exc:
        raise FileFormatError(file, f"not a readable C3D file ({exc})") from exc
    analogs = np.asarray(c3d["data"]["analogs"], dtype=np.float64)
    if analogs.size == 0:
        raise FileFormatError(file, "the C3D file has no analog channels")
    params = c3d["parameters"]
    data = analogs.reshape(analogs.shape[-2], analogs.shape[-1])
    labels = [str(label).strip() for label in params["ANALOG"]["LABELS"]["value"]]
    units = list(params["ANALOG"].get("UNITS", {}).get("value", [""] * len(labels)))
    units = [str(u).strip() for u in units] + [""] * (len(labels) - len(units))
    rate = float(params["ANALOG"]["RATE"]["value"][0])
    metadata_text = str(_parameter(params, "MYODRIVE", "METADATA", "{}"))
    return [
        Recording(
            data=data,
            fs=rate,
            labels=tuple(labels),
            units=tuple(units[: len(labels)]),
            t0=float(str(_parameter(params, "MYODRIVE", "T0_S", 0.0))),
            name=str(_parameter(params, "MYODRIVE", "NAME", file.stem)),
            metadata=json.loads(metadata_text) if metadata_text else {},
        )
    ]
