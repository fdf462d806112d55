"""Variants of the real files, as other subjects' exports write them: each loads to the same
samples under the same canonical labels, or is refused with a named error saying what to
change."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from myodrive import io
from myodrive.errors import FileFormatError, TruncatedFileError
from myodrive.io.labels import LabelWarning, MissingChannelError
from tests.conftest import data_path

CHANNEL = re.compile(r"^Channel (\d+): '([^']*)'(.*)$")
ROWS = 2000  # rows kept of each real file (a multiple of the 50 Hz goniometer's 20)


def _cut(file: Path) -> tuple[list[str], list[list[str]]]:
    """Header channel lines (number, name, rest) and the first ROWS data rows of a real
    file, with the declared counts set to what is kept."""
    lines = file.read_bytes().decode("latin-1").replace("\r\n", "\n").split("\n")
    header, rows = [], []
    for line in lines[1:]:
        match = CHANNEL.match(line)
        if not match:
            break
        rest = match.group(3)
        count = ROWS // 20 if "extrapolated from 50" in rest else ROWS
        rest = re.sub(r"^, \d+ values", f", {count} values", rest)
        header.append([match.group(1), match.group(2), rest])
    start = lines.index("", 1) + 1
    rows = [line.split("\t") for line in lines[start : start + ROWS]]
    return header, rows


def _text(header, rows, *, digital=False, numbers=None) -> str:
    out = ["File Name: variant.log"]
    for k, (number, name, rest) in enumerate(header):
        out.append(f"Channel {numbers[k] if numbers else number}: '{name}'{rest}")
    if digital:
        out.append("Digitals combined: 1 channel")
    out.append("")
    out += [
        "\t".join(r + (["1" if i % 7 == 0 else "0"] if digital else [])) for i, r in enumerate(rows)
    ]
    return "\r\n".join(out) + "\r\n"


def _load(tmp_path, text, encoding="latin-1", name="9Asen.txt"):
    path = tmp_path / name
    path.write_bytes(text.encode(encoding))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", LabelWarning)
        recordings = io.read(path)
    return recordings, [str(w.message) for w in caught]


def _by_label(rec):
    return {label: rec.channel(label) for label in rec.labels}


RENAMES = {
    "case": lambda n: n.upper() if n != n.upper() else n.lower(),
    "accents": lambda n: n.replace("Extension", "Extensión").replace("Biceps", "Bíceps"),
    "prefix": lambda n: f"EMG {n}",
    "suffix": lambda n: f"{n} (R)",
    "side word": lambda n: f"{n} derecho",
    "underscores": lambda n: n.replace(" ", "_").replace("-", "_"),
}
ABBREVIATIONS = {
    "Recto Femoral": "Rect. Fem.", "Biceps Femoral": "Bic. Fem.", "Vasto Medial": "Vast. Med.",
    "EMG Semitendinoso": "Semitend.", "Flexo-Extension": "Flexo-Ext.", "RF": "Rect Fem",
    "BF": "Bic Femoris", "VM": "Vast Medialis", "ST": "Semitend", "FX": "Flex Ext",
}  # fmt: skip
TYPOS = {
    "Recto Femoral": "Recto Femorl", "Biceps Femoral": "Bicpes Femoral",
    "Vasto Medial": "Vasto Medail", "EMG Semitendinoso": "EMG Semitendinsoo",
    "Flexo-Extension": "Flexo-Extensoin", "RF": "Rectus Femoriss", "BF": "Biceps Femoirs",
    "VM": "Vastus Medials", "ST": "Semitendinosuss", "FX": "Flexo Extenison",
}  # fmt: skip


@pytest.fixture(params=["A_TXT/1Asen.txt", "N_TXT/1Nmar.txt"], ids=["A", "N"])
def real(request):
    file = data_path("uci_lower_limb", *request.param.split("/"))
    header, rows = _cut(file)
    return header, rows


def _reference(tmp_path, real):
    header, rows = real
    (emg, angle), _ = _load(tmp_path, _text(header, rows), name="ref.txt")
    return _by_label(emg), angle.data[0]


def _same(recordings, reference):
    emg, angle = recordings[0], recordings[1]
    assert set(emg.labels) == {"RF", "BF", "VM", "ST"}
    assert angle.labels == ("FX",)
    for label, samples in reference[0].items():
        np.testing.assert_allclose(emg.channel(label), samples, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(angle.data[0], reference[1])


@pytest.mark.parametrize("kind", [*RENAMES, "abbreviation", "typo"])
def test_uci_label_variants_load_the_same(tmp_path, real, kind):
    header, rows = real
    reference = _reference(tmp_path, real)
    if kind == "abbreviation":
        renamed = [[n, ABBREVIATIONS[name], r] for n, name, r in header]
    elif kind == "typo":
        renamed = [[n, TYPOS[name], r] for n, name, r in header]
    else:
        renamed = [[n, RENAMES[kind](name), r] for n, name, r in header]
    recordings, messages = _load(tmp_path, _text(renamed, rows), encoding="utf-8")
    _same(recordings, reference)
    if kind == "typo":  # every near miss is reported, naming both spellings
        assert len(messages) == 5 and all("read as" in m for m in messages)
    matches = recordings[0].metadata["label_matches"]
    assert [v[0] for v in matches.values()] == ["RF", "BF", "VM", "ST", "FX"]


@pytest.mark.parametrize("start", [0, 1, 11])
def test_uci_channel_numbering_from_any_start(tmp_path, real, start):
    header, rows = real
    numbers = list(range(start, start + len(header)))
    recordings, _ = _load(tmp_path, _text(header, rows, numbers=numbers))
    _same(recordings, _reference(tmp_path, real))


def test_uci_extra_digital_column(tmp_path, real):
    header, rows = real
    recordings, _ = _load(tmp_path, _text(header, rows, digital=True))
    _same(recordings, _reference(tmp_path, real))
    assert recordings[2].labels == ("DIG",) and recordings[2].data.sum() == len(rows[::7])


@pytest.mark.parametrize("encoding", ["utf-8", "utf-8-sig", "cp1252", "latin-1"])
def test_uci_text_encodings(tmp_path, real, encoding):
    header, rows = real
    accented = [[n, RENAMES["accents"](name), r] for n, name, r in header]
    recordings, messages = _load(tmp_path, _text(accented, rows), encoding=encoding)
    _same(recordings, _reference(tmp_path, real))
    assert not messages


def test_uci_column_order(tmp_path, real, rng):
    header, rows = real
    order = [4, 2, 0, 3, 1]
    text = _text([header[i] for i in order], [[r[i] for i in order] for r in rows])
    recordings, _ = _load(tmp_path, text)
    _same(recordings, _reference(tmp_path, real))
    assert recordings[0].labels == ("VM", "RF", "ST", "BF")  # the file's order


def test_uci_emg_in_microvolts_is_converted(tmp_path, real):
    header, rows = real
    in_uv = [[n, name, r.replace("units: mV", "units: uV")] for n, name, r in header]
    scaled = [[repr(float(c) * 1000) if c.strip() and i < 4 else c for i, c in enumerate(r)]
              for r in rows]  # fmt: skip
    recordings, _ = _load(tmp_path, _text(in_uv, scaled))
    assert recordings[0].units == ("mV",) * 4
    _same(recordings, _reference(tmp_path, real))


def test_uci_unknown_emg_label_kept_angle_found_by_unit(tmp_path, real):
    header, rows = real
    renamed = [[n, "Sensor 7" if k == 1 else "Angulo" if k == 4 else name, r]
               for k, (n, name, r) in enumerate(header)]  # fmt: skip
    recordings, messages = _load(tmp_path, _text(renamed, rows))
    assert recordings[0].labels == ("RF", "Sensor 7", "VM", "ST")
    assert recordings[1].labels == ("Angulo",) and recordings[1].units == ("deg",)
    assert any("'Sensor 7' matches none" in m for m in messages)


def test_uci_refusals_say_what_to_change(tmp_path, real):
    header, rows = real
    no_angle = [[n, "Sensor" if k == 4 else name, r.replace("units: deg", "units: mV")]
                for k, (n, name, r) in enumerate(header)]  # fmt: skip
    with pytest.raises(MissingChannelError, match=r"no goniometer channel.*'FX'"):
        _load(tmp_path, _text(no_angle, rows))
    twice = [[n, "RF" if k == 1 else name, r] for k, (n, name, r) in enumerate(header)]
    if header[0][1] == "RF":  # two channels written "RF": nothing tells them apart
        with pytest.raises(FileFormatError, match="channel labels repeat"):
            _load(tmp_path, _text(twice, rows))
    else:  # "Recto Femoral" and "RF": the exact name wins, the other is kept as written
        recordings, messages = _load(tmp_path, _text(twice, rows))
        assert recordings[0].labels[:2] == ("Recto Femoral", "RF")
        assert any("both match 'RF'" in m for m in messages)
    short = [list(r) for r in rows]
    del short[100][2]  # a field missing in the middle: never padded into the next column
    with pytest.raises(FileFormatError, match="line 108 has 4 fields, expected 5"):
        _load(tmp_path, _text(header, short))
    with pytest.raises(TruncatedFileError, match="declares"):
        _load(tmp_path, _text(header, rows[:-40]))


@pytest.mark.parametrize(
    ("rate", "problem"),
    [("0", r"\(0, 1000\]"), ("2000", r"\(0, 1000\]"), ("30", "whole multiple"), ("-5", "")],
)
def test_uci_goniometer_rates_are_checked(tmp_path, rate, problem):
    header, rows = _cut(data_path("uci_lower_limb", "N_TXT", "1Nmar.txt"))
    header[4][2] = header[4][2].replace("from 50 to", f"from {rate} to")
    with pytest.raises(FileFormatError, match=problem):
        _load(tmp_path, _text(header, rows))


# --- dynamometry workbooks ---------------------------------------------------------------

SHEETS = ("DNM", "EMG_VL", "EMG_BF", "EMG_TA", "EMG_LG")


@pytest.fixture(scope="module")
def workbook_sheets():
    file = data_path("elderly_dynamometry", "ID 1.xlsx")
    book = pd.read_excel(file, sheet_name=None, header=None, nrows=400)
    return {name: book[name] for name in SHEETS}


def _write(path, sheets):
    with pd.ExcelWriter(path) as writer:
        for name, frame in sheets.items():
            frame.to_excel(writer, sheet_name=name, header=False, index=False)
    return path


def _trials(path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", LabelWarning)
        trials = {t.name: t for t in io.read(path)}
    return trials, [str(w.message) for w in caught]


SHEET_VARIANTS = {
    "lower case": {"DNM": "dnm", "EMG_VL": "emg_vl", "EMG_LG": "emg_lg"},
    "spaces and hyphens": {"EMG_VL": "EMG VL", "EMG_BF": "EMG-BF", "EMG_TA": "emg ta "},
    "muscle names": {"EMG_VL": "EMG Vasto Lateral", "EMG_LG": "Gastrocnemio lateral"},
    "force sheet": {"DNM": "Force"},
    "typo": {"EMG_BF": "EMG_BFF", "EMG_TA": "EMG_TAA"},
}


@pytest.mark.parametrize("variant", SHEET_VARIANTS)
def test_workbook_sheet_name_variants(tmp_path, workbook_sheets, variant):
    reference, _ = _trials(_write(tmp_path / "ID 1.xlsx", workbook_sheets))
    renames = SHEET_VARIANTS[variant]
    sheets = {renames.get(k, k): v for k, v in workbook_sheets.items()}
    trials, messages = _trials(_write(tmp_path / "ID 2.xlsx", sheets))
    assert list(trials) == ["VL", "BF", "TA", "GL"]
    for name, trial in trials.items():
        np.testing.assert_array_equal(trial.data, reference[name].data)
        assert trial.labels == ("force", "VL", "BF", "TA", "GL")
    if variant == "typo":
        assert sum("read as" in m for m in messages) == 2


def test_workbook_sheet_order_and_a_missing_or_unknown_sheet(tmp_path, workbook_sheets):
    reference, _ = _trials(_write(tmp_path / "ID 1.xlsx", workbook_sheets))
    backwards = dict(reversed(list(workbook_sheets.items())))
    trials, _ = _trials(_write(tmp_path / "ID 2.xlsx", backwards))
    for name, trial in trials.items():
        np.testing.assert_array_equal(trial.data, reference[name].data)
    partial = {k: v for k, v in workbook_sheets.items() if k != "EMG_TA"}
    partial["Notes"] = pd.DataFrame([["operator: X"]])
    trials, messages = _trials(_write(tmp_path / "ID 3.xlsx", partial))
    assert list(trials) == ["VL", "BF", "GL"]  # the knee trials load all the same
    np.testing.assert_array_equal(trials["VL"].data, reference["VL"].data)
    assert trials["VL"].metadata["skipped_trials"] == {"TA": "no EMG sheet for the TA trial"}
    assert any("'Notes' matches no trial" in m for m in messages)
    no_force = {k: v for k, v in workbook_sheets.items() if k != "DNM"}
    with pytest.raises(FileFormatError, match="DNM"):
        _trials(_write(tmp_path / "ID 4.xlsx", no_force))


def test_workbook_emptied_column_is_reported(tmp_path, workbook_sheets):
    sheets = dict(workbook_sheets)
    moved = sheets["EMG_BF"].copy()
    moved[5] = moved[1]  # the BF channel moved out of place: column B empty, F filled
    moved[1] = np.nan
    sheets["EMG_BF"] = moved
    trials, messages = _trials(_write(tmp_path / "ID 5.xlsx", sheets))
    assert "BF" not in trials and "extra column" in trials["VL"].metadata["skipped_trials"]["BF"]
    assert any("trial BF skipped" in m for m in messages)


def test_uci_more_angle_rows_than_declared_are_refused(tmp_path, real):
    header, rows = real
    extra = [*rows, *(["", "", "", "", "12.5"] for _ in range(60))]
    with pytest.raises(FileFormatError, match="logged angle rows, the header declares"):
        _load(tmp_path, _text(header, extra))


def test_demographics_refuses_what_it_cannot_read(tmp_path):
    from myodrive.io.dynamometry import read_demographics

    bad = tmp_path / "Demographics.xlsx"
    bad.write_bytes(b"not a workbook at all")
    with pytest.raises(FileFormatError, match="not an xlsx workbook"):
        read_demographics(bad)
    pd.DataFrame({"Age": [70, "old"], "Weight": [60, 61], "Height": [160, 170],
                  "BBS Score": [50, 51]}).to_excel(bad, index=False)  # fmt: skip
    with pytest.raises(FileFormatError, match="not a number"):
        read_demographics(bad)
