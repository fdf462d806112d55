"""Runs over a folder of recordings that never stop at one file.

:func:`run_over_files` calls a function on every file; a file it cannot read or evaluate is
skipped with its reason (the error's type and message), every warning raised while it was
read is kept beside its result, and the run finishes the rest. Commands print the skipped
files, write them into their summary, and exit with :data:`EXIT_SKIPPED` when any was
skipped.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Generic, TypeVar

from myodrive.errors import MyodriveError


class SkippedFileWarning(UserWarning):
    """A file of a folder was skipped; the message names it and the reason."""


EXIT_SKIPPED = 3  # a folder command's exit code when files were skipped (2: an error)
log = logging.getLogger("myodrive.folders")
T = TypeVar("T")


@dataclass(frozen=True)
class Skipped:
    """A file a folder run could not use, and why."""

    file: str
    reason: str
    error: str

    def as_dict(self) -> dict[str, str]:
        """JSON-ready form."""
        return {"file": self.file, "reason": self.reason, "error": self.error}


@dataclass
class FolderRun(Generic[T]):
    """What a folder run produced: results per file, files skipped, warnings per file."""

    results: list[tuple[Path, T]] = field(default_factory=list)
    skipped: list[Skipped] = field(default_factory=list)
    warnings: dict[str, list[str]] = field(default_factory=dict)

    @property
    def exit_code(self) -> int:
        """0 when every file was used, :data:`EXIT_SKIPPED` otherwise."""
        return EXIT_SKIPPED if self.skipped else 0

    def summary(self) -> dict[str, Any]:
        """JSON-ready counts, skipped files and warnings."""
        return {
            "files_used": len(self.results),
            "files_skipped": len(self.skipped),
            "skipped": [s.as_dict() for s in self.skipped],
            "warnings": self.warnings,
        }


def run_over_files(files: Iterable[Path], evaluate: Callable[[Path], T]) -> FolderRun[T]:
    """``evaluate(file)`` for every file, in order; a failing file is skipped, not fatal.

    Warnings raised while a file is evaluated are collected in ``FolderRun.warnings``
    (by file name) instead of being shown; the caller reports them.

    An input error (:class:`MyodriveError`, or the file unreadable: ``OSError``) skips the
    file with its message. Any other exception is a fault in myodrive: the file is skipped
    too, with ``"unexpected ..."`` in its reason and the traceback in the log, so one file
    never costs the rest of the run. ``KeyboardInterrupt`` still stops the run.
    """
    run: FolderRun[T] = FolderRun()
    for file in files:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                result = evaluate(file)
            except (MyodriveError, OSError) as exc:
                run.skipped.append(
                    Skipped(file.name, " ".join(str(exc).split()), type(exc).__name__)
                )
                log.warning("skipped %s: %s", file, exc)
                continue
            except Exception as exc:
                log.exception("unexpected error on %s", file)
                run.skipped.append(
                    Skipped(file.name, f"unexpected {type(exc).__name__}: {exc}", "internal")
                )
                continue
            finally:
                messages = [str(w.message) for w in caught]
                if messages:
                    key = file.name if file.name not in run.warnings else str(file)
                    run.warnings[key] = messages
        run.results.append((file, result))
    return run
