"""The durable evaluation log: one CSV line per evaluation, appended, flushed and synced to
disk as it finishes, each line ending in a CRC-32 of its content so a line cut by a crash
(kill -9 mid-write) is recognised and dropped, never trusted.

Columns: ``index, phase, seed, <parameter names...>, <error>, <extras...>, crc32``, the
error's and the extras' names those of the objective (the insect's: ``error_deg2, rms_deg``);
numbers are written with 17 significant digits, so a resumed run reads back exactly what
was measured.
"""

from __future__ import annotations

import os
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from myodrive.errors import FileFormatError, ParameterError
from myodrive.recording import FloatArray


@dataclass(frozen=True)
class LoggedEvaluation:
    """One line of the log."""

    index: int
    phase: str
    seed: int
    params: FloatArray
    error: float
    extras: dict[str, float]


def _crc(text: str) -> str:
    return f"{zlib.crc32(text.encode()):08x}"


class EvaluationLog:
    """Append-only evaluation log at ``path`` for parameters called ``names``.

    ``measures`` names the error's column and then the extras' (``("error_deg2",
    "rms_deg")``); None takes them from the header of the log at ``path``, to read a log
    whose objective is not at hand."""

    def __init__(
        self, path: Path, names: tuple[str, ...], measures: tuple[str, ...] | None = None
    ) -> None:
        self.path = Path(path)
        self.names = names
        if measures is None:
            measures = self._measures_in_header()
        if not measures:
            raise ParameterError("an evaluation log needs at least the error's column")
        self.error_name, self.extra_names = measures[0], measures[1:]
        self.header = ",".join(["index", "phase", "seed", *names, *measures, "crc32"])
        self.dropped_last_line = False

    def _measures_in_header(self) -> tuple[str, ...]:
        with self.path.open(encoding="utf-8", errors="replace") as handle:
            cells = handle.readline().rstrip("\n").split(",")
        measures = tuple(cells[3 + len(self.names) : -1])
        fixed = cells[: 3 + len(self.names)] == ["index", "phase", "seed", *self.names]
        if not (fixed and measures and cells[-1] == "crc32"):
            raise FileFormatError(self.path, "not an evaluation log of these parameters")
        return measures

    def read(self) -> list[LoggedEvaluation]:
        """Every intact evaluation; a damaged *last* line is dropped (and the file cut back
        to the last intact line), damage anywhere else is an error."""
        if not self.path.exists():
            return []
        raw = self.path.read_bytes()
        text = raw.decode("utf-8", errors="replace")
        lines = text.split("\n")
        if not lines or lines[0] != self.header:
            raise FileFormatError(self.path, "not an evaluation log of this run (header differs)")
        complete = lines[1:-1] if text.endswith("\n") else lines[1:]
        partial_tail = not text.endswith("\n")
        rows: list[LoggedEvaluation] = []
        keep_bytes = len((lines[0] + "\n").encode())
        for number, line in enumerate(complete, start=2):
            last = number == len(complete) + 1
            row = self._parse(line)
            if row is None or (last and partial_tail) or row.index != len(rows):
                if last:
                    self.dropped_last_line = True
                    break
                raise FileFormatError(self.path, f"line {number} is damaged (not the last line)")
            rows.append(row)
            keep_bytes += len((line + "\n").encode())
        if self.dropped_last_line or partial_tail:
            with self.path.open("r+b") as handle:
                handle.truncate(keep_bytes)
        return rows

    def _parse(self, line: str) -> LoggedEvaluation | None:
        cells = line.split(",")
        if len(cells) != 5 + len(self.names) + len(self.extra_names):
            return None
        body, crc = ",".join(cells[:-1]), cells[-1]
        if _crc(body) != crc:
            return None
        try:
            values = [float(c) for c in cells[3:-1]]
            d = len(self.names)
            return LoggedEvaluation(
                int(cells[0]),
                cells[1],
                int(cells[2]),
                np.array(values[:d]),
                values[d],
                dict(zip(self.extra_names, values[d + 1 :], strict=True)),
            )
        except ValueError:
            return None

    def append(self, rows: list[LoggedEvaluation]) -> None:
        """Append evaluations and make them durable (flush + fsync) before returning."""
        new = not self.path.exists() or self.path.stat().st_size == 0
        with self.path.open("a", encoding="utf-8") as handle:
            if new:
                handle.write(self.header + "\n")
            for row in rows:
                cells = [str(row.index), row.phase, str(row.seed)]
                cells += [repr(float(v)) for v in row.params]
                cells.append(repr(float(row.error)))
                cells += [repr(float(row.extras[name])) for name in self.extra_names]
                body = ",".join(cells)
                handle.write(f"{body},{_crc(body)}\n")
                handle.flush()
                os.fsync(handle.fileno())
