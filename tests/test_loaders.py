"""Every loader on every real file in the shared data folder, and on synthetic files
holding the quirks the data set's README lists."""

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from myodrive import io
from myodrive.errors import FileFormatError, TruncatedFileError
from myodrive.io.dynamometry import load_dynamometry_workbook, read_demographics
from myodrive.io.labels import LabelWarning
from myodrive.io.myo import load_myo_dataset
from myodrive.io.uci_lower_limb import load_uci_txt
from tests.conftest import data_path

DECLARED = re.compile(r"Channel\s+\d+:\s*'[^']*',\s*(\d+)\s+values")


def uci_files():
    folder = data_path("uci_lower_limb")
    files = sorted(folder.glob("*_TXT/*.txt"))
    assert len(files) == 24
    return files


def test_every_uci_file_matches_its_declared_counts():
    for file in uci_files():
        declared = [int(n) for n in DECLARED.findall(file.read_bytes().decode("latin-1"))]
        emg, angle = io.read(file)
        assert emg.labels == ("RF", "BF", "VM", "ST") and emg.units == ("mV",) * 4
        assert emg.n_samples == declared[0], file.name
        assert emg.fs == 1000.0
        assert angle.labels == ("FX",) and angle.units == ("deg",)
        assert angle.n_samples == declared[4], file.name
        if "extrapolated from 50" in file.read_text(encoding="latin-1"):
            assert angle.fs == 50.0
        assert np.isfinite(emg.data).all()


def test_uci_gait_angle_runs_past_the_emg_and_logged_mode():
    file = data_path("uci_lower_limb", "N_TXT", "1Nmar.txt")
    emg, angle = load_uci_txt(file)
    _, logged = load_uci_txt(file, goniometer="logged")
    assert logged.fs == 1000.0 and logged.n_samples == 20 * angle.n_samples == 5700
    assert logged.n_samples > emg.n_samples  # 19 angle-only rows after the EMG
    np.testing.assert_array_equal(logged.data[0, ::20], angle.data[0])
    assert emg.metadata["corrupt_cells"] == [{"line": 5690, "column": 5, "text": "7.5V"}]
    assert np.isnan(logged.data).sum() == 1  # the corrupt cell, reported not repaired


def test_uci_spanish_names_and_channel_numbering():
    file = data_path("uci_lower_limb", "A_TXT", "1Amar.txt")
    emg, angle = io.read(file)
    assert emg.labels == ("RF", "BF", "VM", "ST")
    assert emg.metadata["header_names"][0] == "Recto Femoral"
    assert angle.fs == 1000.0 and angle.n_samples == 12973


def test_uci_duplicate_recordings_are_recognisable():
    digests = {
        name: io.read(data_path("uci_lower_limb", "N_TXT", name))[0].metadata["samples_sha1"]
        for name in ("1Nsen.txt", "2Nsen.txt", "1Npie.txt", "2Npie.txt", "3Nsen.txt")
    }
    assert digests["1Nsen.txt"] == digests["2Nsen.txt"]
    assert digests["1Npie.txt"] == digests["2Npie.txt"]
    assert len(set(digests.values())) == 3


def test_uci_short_last_row():
    emg, angle = io.read(data_path("uci_lower_limb", "N_TXT", "4Nsen.txt"))
    assert emg.n_samples == 15601 and angle.n_samples == 780


SYNTHETIC_HEADER = (
    "File Name: demo.log\r"
    "Channel 3: 'Recto Femoral', 4 values, engineering units: mV, no filters.\r"
    "Channel 4: 'Biceps Femoral', 4 values, engineering units: mV, no filters.\r"
    "Channel 5: 'Vasto Medial', 4 values, engineering units: mV, no filters.\r"
    "Channel 6: 'EMG Semitendinoso', 4 values, engineering units: mV, no filters.\r"
    "Channel 7: 'Flexo-Extension', 4 values, engineering units: deg, no filters.\r"
)


def test_uci_bare_cr_and_digital_column(tmp_path):
    text = (
        SYNTHETIC_HEADER + "Digitals combined: 1 channel\r\r"
        "0.1\t0.2\t0.3\t0.4\t10\t0\r0.1\t0.2\t0.3\t0.4\t11\t1\r"
        "0.1\t0.2\t0.3\t0.4\t12\t1\r0.1\t0.2\t0.3\t0.4\t13\t0\r\t\t\t\t\t\r"
    )
    path = tmp_path / "9Asen.txt"
    path.write_bytes(text.encode("latin-1"))
    emg, angle, digital = io.read(path)
    assert emg.n_samples == 4 and angle.data[0].tolist() == [10, 11, 12, 13]
    assert digital.data[0].tolist() == [0, 1, 1, 0]


def test_uci_truncated_and_malformed(tmp_path):
    path = tmp_path / "1Asen.txt"
    path.write_bytes((SYNTHETIC_HEADER + "\r" + "0.1\t0.2\t0.3\t0.4\t10\r" * 3).encode())
    with pytest.raises(TruncatedFileError, match="declares 4"):
        io.read(path)
    path.write_bytes((SYNTHETIC_HEADER + "\r" + "0.1\t0.2\tzz\t0.4\t10\r" * 4).encode())
    with pytest.raises(FileFormatError, match="'zz' is not a number"):
        io.read(path)
    path.write_bytes(b"0.1\t0.2\t0.3\t0.4\t10\r\n")
    with pytest.raises(FileFormatError):  # no 'File Name:' header
        io.read(path)
    with pytest.raises(FileFormatError, match="missing header"):
        load_uci_txt(path)


def test_every_dynamometry_workbook():
    files = sorted(data_path("elderly_dynamometry").glob("ID *.xlsx"))
    assert files
    for file in files:
        trials = io.read(file)
        assert [t.name for t in trials] == ["VL", "BF", "TA", "GL"]
        raw = pd.read_excel(file, sheet_name="DNM", header=None).to_numpy()
        for column, trial in enumerate(trials):
            assert trial.fs == 2000.0 and trial.labels == ("force", "VL", "BF", "TA", "GL")
            assert trial.units == ("kgf", "uV", "uV", "uV", "uV")
            assert trial.n_samples == raw.shape[0] == 20001  # 10 s at 2 kHz, + 1
            np.testing.assert_array_equal(trial.channel("force"), raw[:, column])
            assert (
                "inference" in trial.metadata["units_inferred"]
                or "inferred" in trial.metadata["units_inferred"]
                or "not stated" in trial.metadata["units_inferred"]
            )
            assert sum(trial.nan_counts) == sum(
                trial.n_samples - v for v in trial.metadata["valid_samples"].values()
            )


def test_demographics_workbook():
    people = read_demographics(data_path("elderly_dynamometry", "Demographics.xlsx"))
    assert len(people) == 30 and people[0]["age_years"] == 74.0
    with pytest.raises(FileFormatError, match="DNM"):
        io.read(data_path("elderly_dynamometry", "Demographics.xlsx"))


def write_workbook(path: Path, force: np.ndarray, emg: dict[str, np.ndarray]) -> Path:
    with pd.ExcelWriter(path) as writer:
        pd.DataFrame(force).to_excel(writer, sheet_name="DNM", header=False, index=False)
        for sheet, values in emg.items():
            pd.DataFrame(values).to_excel(writer, sheet_name=sheet, header=False, index=False)
    return path


def test_nan_padded_short_trial_is_reported(tmp_path, rng):
    force = rng.uniform(1, 20, (50, 4))
    force[40:, 2] = np.nan  # the TA trial is 10 samples shorter
    emg = {s: rng.standard_normal((50, 4)) for s in ("EMG_VL", "EMG_BF", "EMG_TA", "EMG_LG")}
    emg["EMG_TA"][40:, :] = np.nan
    path = write_workbook(tmp_path / "ID 9.xlsx", force, emg)
    trials = {t.name: t for t in load_dynamometry_workbook(path)}
    assert trials["TA"].nan_counts == (10, 10, 10, 10, 10)
    assert trials["TA"].metadata["valid_samples"]["force"] == 40
    assert trials["VL"].nan_counts == (0,) * 5
    trimmed = {t.name: t for t in load_dynamometry_workbook(path, trim_missing=True)}
    assert trimmed["TA"].n_samples == 40 and trimmed["TA"].metadata["trimmed_padding_samples"] == 10
    bad = force.copy()
    bad[5, 0] = np.nan  # a hole inside the VL trial's force: that trial only is refused
    with pytest.warns(LabelWarning, match="NaN inside the trial; trial VL skipped"):
        kept = load_dynamometry_workbook(write_workbook(tmp_path / "ID 8.xlsx", bad, emg))
    assert [t.name for t in kept] == ["BF", "TA", "GL"]
    assert "NaN inside" in kept[0].metadata["skipped_trials"]["VL"]
    bad[:, 1:] = np.nan
    emg["EMG_VL"][:] = 0.0
    with pytest.raises(FileFormatError, match="no readable trial"):
        load_dynamometry_workbook(write_workbook(tmp_path / "ID 7.xlsx", bad, emg))


def test_every_myo_file():
    folder = data_path("myo_gestures", "myo_dataset")
    recordings = load_myo_dataset(folder)
    assert len(recordings) == 20
    assert [r.name for r in io.read(folder)] == [r.name for r in recordings]
    for rec in recordings:
        r, c = rec.metadata["repetition"], rec.metadata["gesture_class"]
        lines = (folder / f"R_{r}_C_{c}_EMG.csv").read_text().splitlines()
        assert rec.n_samples == len(lines) and rec.n_channels == 8 and rec.fs == 200.0
        assert np.abs(rec.data).max() <= 128
    assert {(r.metadata["gesture_class"]) for r in recordings} == set(range(5))


def test_myo_bad_rows(tmp_path):
    path = tmp_path / "R_0_C_1_EMG.csv"
    path.write_text("1,2,3,4,5,6,7,8\n1,2,3\n")
    with pytest.raises(FileFormatError, match="line 2 has 3 fields"):
        io.read(path)
