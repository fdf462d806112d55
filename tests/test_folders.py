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


def test_a_myo_folder_with_a_broken_file_loads_the_rest(tmp_path):
    import shutil

    import pytest

    from myodrive import io
    from myodrive.errors import ParameterError
    from myodrive.io.folders import SkippedFileWarning
    from tests.conftest import data_path

    source = data_path("myo_gestures", "myo_dataset")
    for name in ("R_0_C_0_EMG.csv", "R_1_C_0_EMG.csv"):
        shutil.copy(source / name, tmp_path / name)
    (tmp_path / "R_2_C_0_EMG.csv").write_text("1,2,3\n")
    with pytest.warns(SkippedFileWarning, match="skipped R_2_C_0_EMG.csv: .*3 fields"):
        recordings = io.read(tmp_path)
    assert [r.name for r in recordings] == ["R0_C0", "R1_C0"]
    assert recordings[0].metadata["skipped_files"][0]["file"] == "R_2_C_0_EMG.csv"
    for name in ("R_0_C_0_EMG.csv", "R_1_C_0_EMG.csv"):
        (tmp_path / name).write_text("x\n")
    with pytest.raises(ParameterError, match="no Myo file could be read"):
        io.read(tmp_path)
