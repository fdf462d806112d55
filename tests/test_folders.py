"""Folder runs finish every file: a failing one is skipped with its reason."""

import warnings
from pathlib import Path

from myodrive.errors import FileFormatError
from myodrive.io.folders import EXIT_SKIPPED, run_over_files


def test_a_failing_file_is_skipped_and_the_rest_finished():
    def evaluate(path: Path) -> int:
        if path.name == "bad.txt":
            raise FileFormatError(path, "line 3 has 4 fields")
        if path.name == "bug.txt":
            raise KeyError("x")
        if path.name == "gone.txt":
            raise FileNotFoundError("gone.txt: no such file")
        warnings.warn("label 'Sensor' kept as written", UserWarning, stacklevel=1)
        return len(path.name)

    files = [Path(n) for n in ("a.txt", "bad.txt", "bug.txt", "gone.txt", "bb.txt")]
    run = run_over_files(files, evaluate)
    assert [(p.name, r) for p, r in run.results] == [("a.txt", 5), ("bb.txt", 6)]
    assert [s.file for s in run.skipped] == ["bad.txt", "bug.txt", "gone.txt"]
    assert run.skipped[0].error == "FileFormatError" and "line 3" in run.skipped[0].reason
    assert run.skipped[1].error == "internal" and "unexpected KeyError" in run.skipped[1].reason
    assert run.warnings == {n: ["label 'Sensor' kept as written"] for n in ("a.txt", "bb.txt")}
    assert run.exit_code == EXIT_SKIPPED
    assert run.summary()["files_skipped"] == 3
    assert run_over_files(files[:1], evaluate).exit_code == 0
