"""Seed files for fuzzing, from the real recordings of the shared data folder.

- ``csv``, ``h5``, ``c3d``, ``edf``: one Myo gesture recording (8 channels at 200 Hz,
  LibEMG test data, MIT licence) written by myodrive's own writers;
- ``myo``, ``uci``: a real file as it is (``R_0_C_0_EMG.csv``, the smallest healthy-subject
  DataLOG export);
- ``xlsx``: the first :data:`XLSX_ROWS` rows of every sheet of ``ID 1.xlsx`` (Silva et al.
  2024, CC0 1.0) written again as a small workbook, so that a case reads in milliseconds.
"""

from __future__ import annotations

import io as bytes_io
import tempfile
from pathlib import Path

import openpyxl

from myodrive import io
from myodrive.testing.fuzz import Seed

FORMATS = ("csv", "h5", "c3d", "edf", "myo", "uci", "xlsx")
XLSX_ROWS = 40
_MYO = Path("myo_gestures", "myo_dataset", "R_0_C_0_EMG.csv")


def _written(data_dir: Path, suffix: str) -> bytes:
    rec = io.read_one(data_dir / _MYO)
    with tempfile.TemporaryDirectory() as folder:
        path = io.write(rec, Path(folder) / f"seed{suffix}")
        return path.read_bytes()


def _small_workbook(source: Path) -> bytes:
    book = openpyxl.load_workbook(source, read_only=True)
    small = openpyxl.Workbook()
    small.remove(small.active)
    for sheet in book.worksheets:
        target = small.create_sheet(sheet.title)
        for row in sheet.iter_rows(max_row=XLSX_ROWS, values_only=True):
            target.append(list(row))
    book.close()
    out = bytes_io.BytesIO()
    small.save(out)
    return out.getvalue()


def make_seed(fmt: str, data_dir: Path) -> Seed:
    """The seed of format ``fmt`` (one of :data:`FORMATS`) from ``data_dir``."""
    if fmt in ("csv", "h5", "c3d", "edf"):
        return Seed(fmt, f"mutant.{fmt}", _written(data_dir, f".{fmt}"))
    if fmt == "myo":
        return Seed(fmt, _MYO.name, (data_dir / _MYO).read_bytes())
    if fmt == "uci":
        files = sorted((data_dir / "uci_lower_limb" / "N_TXT").glob("*.txt"))
        smallest = min(files, key=lambda p: (p.stat().st_size, p.name))
        return Seed(fmt, "mutant.txt", smallest.read_bytes())
    if fmt == "xlsx":
        workbook = data_dir / "elderly_dynamometry" / "ID 1.xlsx"
        return Seed(fmt, "mutant.xlsx", _small_workbook(workbook))
    raise ValueError(f"unknown fuzz format {fmt!r}; known: {FORMATS}")
