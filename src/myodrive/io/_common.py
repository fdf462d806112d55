"""Shared by the readers: path checks, line splitting, and silencing native libraries."""

from __future__ import annotations

import ctypes
import os
import re
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from myodrive.errors import EmptyFileError, FileFormatError

_LINE_BREAK = re.compile(r"\r\n|\r|\n")


def existing_file(path: str | Path) -> Path:
    """Return ``path`` as a Path after checking it is a non-empty regular file.

    Raises
    ------
    FileNotFoundError
        The path does not exist.
    IsADirectoryError
        The path is a folder.
    EmptyFileError
        The file has zero bytes.
    """
    file = Path(path)
    if not file.exists():
        raise FileNotFoundError(f"{file}: no such file")
    if file.is_dir():
        raise IsADirectoryError(f"{file}: is a folder, not a file")
    if file.stat().st_size == 0:
        raise EmptyFileError(file, "the file is empty")
    return file


def decode_text_lines(path: Path, encodings: tuple[str, ...] = ("utf-8",)) -> tuple[list[str], str]:
    """Lines of a text file in the first of ``encodings`` that decodes it, and that
    encoding; CRLF, bare CR and LF line ends alike, a final empty line dropped.

    Raises
    ------
    FileFormatError
        No encoding decodes the file.
    EmptyFileError
        The file holds only blank lines.
    """
    raw = path.read_bytes()
    for encoding in encodings:
        try:
            text = raw.decode(encoding)
        except UnicodeDecodeError as exc:
            reason = exc.reason
            continue
        lines = _LINE_BREAK.split(text)
        if lines and lines[-1] == "":
            lines.pop()
        if not any(line.strip() for line in lines):
            raise EmptyFileError(path, "the file holds only blank lines")
        return lines, encoding
    raise FileFormatError(path, f"not a {' or '.join(encodings)} text file ({reason})")


def read_text_lines(path: Path, encoding: str = "utf-8") -> list[str]:
    """Lines of a text file (:func:`decode_text_lines` with one encoding)."""
    return decode_text_lines(path, (encoding,))[0]


def parse_float(cell: str, path: Path, line_number: int, column: int) -> float:
    """A cell as float, or :class:`FileFormatError` naming line and column (1-based)."""
    try:
        return float(cell)
    except ValueError:
        raise FileFormatError(
            path, f"line {line_number}, column {column}: {cell!r} is not a number"
        ) from None


_LIBC = ctypes.CDLL(None)


@contextmanager
def quiet_stdout() -> Iterator[None]:
    """Send what native code prints to standard output (file descriptor 1) to the null
    device while the block runs, so that machine-readable output (``--json``) stays
    clean; descriptor 1 is restored afterwards, C's buffer flushed first."""
    sys.stdout.flush()
    _LIBC.fflush(None)
    saved = os.dup(1)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
        yield
    finally:
        _LIBC.fflush(None)
        os.dup2(saved, 1)
        os.close(saved)
